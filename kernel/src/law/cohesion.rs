//! Cohesion slot: attraction at contact.

use super::lanes::{CohesionOutputX, KinematicsX, NormalOutputX};
use super::{CohesionLaw, CohesionOutput, Kinematics, NormalOutput};

/// No attraction (the paper's model).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoCohesion;

impl CohesionLaw for NoCohesion {
    type History = ();
    #[inline(always)]
    fn force(&self, _h: &mut (), _k: &Kinematics, _n: &NormalOutput) -> CohesionOutput {
        CohesionOutput::default()
    }
    #[inline(always)]
    fn force_lanes<const W: usize>(&self, _h: &mut [(); W], _k: &KinematicsX<W>, _n: &NormalOutputX<W>) -> CohesionOutputX<W> {
        CohesionOutputX::default()
    }
}
