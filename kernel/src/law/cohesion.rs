//! Cohesion slot: attraction at contact.

use super::lanes::{CohesionOutputX4, KinematicsX4, NormalOutputX4};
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
    fn force_x4(&self, _h: &mut [(); 4], _k: &KinematicsX4, _n: &NormalOutputX4) -> CohesionOutputX4 {
        CohesionOutputX4::default()
    }
}
