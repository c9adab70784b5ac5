//! What a world measures besides the ledger and the collisions: drive power and torque, the
//! jar probe of the last step, and counters of the kernel's own work.

use crate::math::Vec3;

/// Drive power and torque, integrated over time since the last statistics reset.
///
/// For a jar that translates on a circle, the drive's power is the jar's force on the balls
/// dotted with the jar velocity, P = F·v_jar, and the drive torque about the orbit centre is
/// T_drive = (x_jar − c) × F; since v_jar = Ω ẑ × (x_jar − c), P = Ω T_drive,z exactly (Eq. 25).
/// The paper's Eq. (24) sums (r_a − c) × F_a over the contact points r_a instead: that adds the
/// moment of the contact forces about the jar's own centre, which for a non-rotating jar is
/// carried by the bearing and does no work. Both are kept, to show the difference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveStats {
    /// ∫ F·v_jar dt [J].
    pub energy: f64,
    /// ∫ T_drive,z dt [N m s].
    pub torque_drive_z_dt: f64,
    /// ∫ Ω T_drive,z dt [J].
    pub omega_torque_drive_dt: f64,
    /// ∫ T_eq24,z dt [N m s]: torque of the ball forces on the jar about the orbit centre,
    /// lever arms to the contact points (Eq. 24 as written).
    pub torque_eq24_z_dt: f64,
    /// ∫ Ω T_eq24,z dt [J].
    pub omega_torque_eq24_dt: f64,
    /// ∫ Ω dt [rad].
    pub angle: f64,
    /// Time covered [s].
    pub time: f64,
}

impl DriveStats {
    /// Mean drive power ⟨F·v_jar⟩ [W].
    pub fn mean_power(&self) -> f64 {
        if self.time > 0.0 { self.energy / self.time } else { 0.0 }
    }
    /// ⟨Ω T_drive,z⟩ [W] (equal to the mean power).
    pub fn mean_omega_torque(&self) -> f64 {
        if self.time > 0.0 { self.omega_torque_drive_dt / self.time } else { 0.0 }
    }
    /// Mean drive torque about the orbit centre [N m].
    pub fn mean_torque(&self) -> f64 {
        if self.time > 0.0 { self.torque_drive_z_dt / self.time } else { 0.0 }
    }
    /// Mean Eq. (24) torque (ball forces on the jar, contact-point levers) [N m].
    pub fn mean_torque_eq24(&self) -> f64 {
        if self.time > 0.0 { self.torque_eq24_z_dt / self.time } else { 0.0 }
    }
    /// −⟨Ω T_eq24,z⟩ [W]: what Eq. (25) with Eq. (24) as written gives for the drive power.
    pub fn mean_power_eq24(&self) -> f64 {
        if self.time > 0.0 { -self.omega_torque_eq24_dt / self.time } else { 0.0 }
    }
}

/// What one step measured at the jar.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JarProbe {
    /// Total force of the jar on the balls [N].
    pub force_on_balls: Vec3,
    /// Drive power F·v_jar [W].
    pub drive_power: f64,
    /// Drive torque about the orbit centre, z [N m].
    pub drive_torque_z: f64,
    /// Eq. (24) torque of the ball forces on the jar, z [N m].
    pub torque_eq24_z: f64,
}

/// Counters of the kernel's own work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorkCounters {
    pub steps: u64,
    pub neighbour_rebuilds: u64,
    /// Open ball–ball and ball–wall contacts after the last step.
    pub open_ball_ball: u64,
    pub open_ball_wall: u64,
    /// Candidate pairs in the neighbour list.
    pub candidate_pairs: u64,
}
