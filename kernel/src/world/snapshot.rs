//! Save and restore the complete dynamic state through one visitor.

use super::World;
use crate::contacts::WALL_SLOTS;
use crate::jar::Wall;
use crate::law::ContactLaw;
use crate::snapshot::{SnapshotError, StateVisitor, Visit};

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Visits the complete dynamic state in a fixed order: to save it, pass a visitor that
    /// records each value; to restore it into a world built from the same configuration, pass
    /// one that overwrites each value. The configuration and the laws are not part of it.
    ///
    /// Saving compacts the neighbour list to the open contacts and schedules a rebuild; the
    /// results do not depend on when the list is rebuilt (pairs are always evaluated in key
    /// order and only overlapping ones act), so a run continued from a snapshot is
    /// bit-identical to one that never stopped.
    pub fn visit_state(&mut self, v: &mut impl StateVisitor) -> Result<(), SnapshotError> {
        if self.failed.is_some() {
            return Err(SnapshotError::Failed);
        }
        v.u64(&mut self.step);
        v.f64(&mut self.time);
        let (mut phase, mut omega, mut set) = (self.jar.phase, self.jar.omega, self.jar.omega_setpoint);
        v.f64(&mut phase);
        v.f64(&mut omega);
        v.f64(&mut set);
        if !(phase.is_finite() && omega.is_finite() && set.is_finite()) {
            return Err(SnapshotError::Corrupt { what: "jar phase or speed" });
        }
        self.jar.restore(phase, omega, set);
        self.jar_position = self.jar.position();
        v.vec3(&mut self.jar_drift_velocity);
        v.vec3(&mut self.wall_spring_prev);
        v.f64(&mut self.elastic);
        v.f64(&mut self.r_max);
        v.f64(&mut self.skin);

        // Balls.
        let b = &mut self.balls;
        v.usize(&mut b.len);
        if b.len > N {
            let len = b.len;
            b.len = 0;
            return Err(SnapshotError::Capacity { what: "balls", len, capacity: N });
        }
        for i in 0..b.len {
            for a in [&mut b.position, &mut b.velocity, &mut b.angular_velocity] {
                v.f64(&mut a.x[i]);
                v.f64(&mut a.y[i]);
                v.f64(&mut a.z[i]);
            }
            v.f64(&mut b.radius[i]);
            v.f64(&mut b.mass[i]);
            v.f64(&mut b.inv_mass[i]);
            v.f64(&mut b.inertia[i]);
            v.f64(&mut b.inv_inertia[i]);
        }

        // Open ball–ball contacts: compact the table to them, in key order.
        let t = &mut self.pairs[self.current];
        let mut open = 0usize;
        for s in 0..t.len {
            if t.active[s] {
                t.key[open] = t.key[s];
                t.r_eff[open] = t.r_eff[s];
                t.m_eff[open] = t.m_eff[s];
                t.i_eff[open] = t.i_eff[s];
                t.history[open] = t.history[s];
                t.collision[open] = t.collision[s];
                t.active[open] = true;
                open += 1;
            }
        }
        t.len = open;
        v.usize(&mut t.len);
        if t.len > C {
            let len = t.len;
            t.len = 0;
            return Err(SnapshotError::Capacity { what: "contacts", len, capacity: C });
        }
        for s in 0..t.len {
            let mut k = t.key[s] as u64;
            v.u64(&mut k);
            let (i, j) = ((k >> 16) as usize, (k & 0xFFFF) as usize);
            if k > u32::MAX as u64 || i >= j || j >= self.balls.len {
                t.len = 0;
                return Err(SnapshotError::Corrupt { what: "contact key" });
            }
            t.key[s] = k as u32;
            t.active[s] = true;
            t.history[s].visit(v);
            t.collision[s].visit(v);
        }
        self.needs_rebuild = true;

        // Wall contacts: the slots the wall uses (the analytic wall's three, a mesh's four), so
        // an analytic world's layout is the one it had with three slots.
        let w = &mut self.walls;
        let slots = if self.mesh.wall.is_some() { WALL_SLOTS } else { Wall::ALL.len() };
        for i in 0..self.balls.len {
            for slot in 0..slots {
                v.bool(&mut w.active[i][slot]);
                if w.active[i][slot] {
                    w.history[i][slot].visit(v);
                    w.collision[i][slot].visit(v);
                    if self.mesh.wall.is_some() {
                        // The mesh contact's key (patch or triangle); absent for analytic walls.
                        let mut k = self.mesh.key[i][slot] as u64;
                        v.u64(&mut k);
                        self.mesh.key[i][slot] = k as u32;
                    }
                } else {
                    w.history[i][slot] = L::History::default();
                }
            }
        }

        // Liquid bridges, when the world has them.
        if self.cfg.bridge.is_on() {
            self.bridges.visit(v, self.balls.len)?;
        }

        // Ledger, statistics.
        self.ledger.step.visit(v);
        self.ledger.total.visit(v);
        self.ledger.start.visit(v);
        self.collisions.visit(v);
        let d = &mut self.drive;
        for x in [
            &mut d.energy,
            &mut d.torque_drive_z_dt,
            &mut d.omega_torque_drive_dt,
            &mut d.torque_eq24_z_dt,
            &mut d.omega_torque_eq24_dt,
            &mut d.angle,
            &mut d.time,
        ] {
            v.f64(x);
        }
        let p = &mut self.probe;
        v.vec3(&mut p.force_on_balls);
        v.f64(&mut p.drive_power);
        v.f64(&mut p.drive_torque_z);
        v.f64(&mut p.torque_eq24_z);
        let g = &mut self.grid;
        v.u64(&mut g.instants);
        for r in 0..crate::grid::GRID_Y {
            for c in 0..crate::grid::GRID_X {
                v.u64(&mut g.samples[r][c]);
                v.vec3(&mut g.sum_v[r][c]);
                v.f64(&mut g.sum_v2[r][c]);
            }
        }
        let k = &mut self.counters;
        for x in [&mut k.steps, &mut k.neighbour_rebuilds, &mut k.open_ball_ball, &mut k.open_ball_wall, &mut k.candidate_pairs] {
            v.u64(x);
        }
        // Check what a reader restored.
        let b = &self.balls;
        for i in 0..b.len {
            let ok = b.position.get(i).is_finite()
                && b.velocity.get(i).is_finite()
                && b.angular_velocity.get(i).is_finite()
                && b.radius[i] > 0.0
                && b.mass[i] > 0.0;
            if !ok {
                return Err(SnapshotError::Corrupt { what: "ball state" });
            }
        }
        self.build_position = self.balls.position;
        self.mesh.stale = true;
        self.refresh_stored();
        Ok(())
    }

}
