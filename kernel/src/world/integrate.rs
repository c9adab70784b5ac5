//! Semi-implicit Euler: the drift before the contacts and the kick after them, per ball over
//! exact-length slices (so the loops vectorise).

use super::World;
use crate::law::ContactLaw;

impl<const N: usize, const C: usize, L: ContactLaw> World<N, C, L> {
    /// Drift x += v dt of every ball, and zeroes its force and torque for the contact stage.
    /// Returns whether a ball is now farther than √`limit2` from where the neighbour list was
    /// built (or the distance is not a number).
    #[inline(always)]
    pub(super) fn drift(&mut self, dt: f64, limit2: f64) -> bool {
        let n = self.balls.len;
        let b = &mut self.balls;
        let (px, py, pz) = (&mut b.position.x[..n], &mut b.position.y[..n], &mut b.position.z[..n]);
        let (vx, vy, vz) = (&b.velocity.x[..n], &b.velocity.y[..n], &b.velocity.z[..n]);
        let bp = &self.build_position;
        let (bx, by, bz) = (&bp.x[..n], &bp.y[..n], &bp.z[..n]);
        let (fx, fy, fz) = (&mut b.force.x[..n], &mut b.force.y[..n], &mut b.force.z[..n]);
        let (tx, ty, tz) = (&mut b.torque.x[..n], &mut b.torque.y[..n], &mut b.torque.z[..n]);
        let mut far = false;
        for i in 0..n {
            px[i] += vx[i] * dt;
            py[i] += vy[i] * dt;
            pz[i] += vz[i] * dt;
            let (dx, dy, dz) = (px[i] - bx[i], py[i] - by[i], pz[i] - bz[i]);
            far |= !(dx * dx + dy * dy + dz * dz <= limit2);
            fx[i] = 0.0;
            fy[i] = 0.0;
            fz[i] = 0.0;
            tx[i] = 0.0;
            ty[i] = 0.0;
            tz[i] = 0.0;
        }
        far
    }

    /// Kick v += (F + m g)/m dt, ω += τ/I dt of every ball (gravity added to the force), keeping
    /// the mid-step velocities for the ledger. Returns whether every position and velocity is
    /// finite.
    #[inline(always)]
    pub(super) fn kick(&mut self, dt: f64) -> bool {
        let n = self.balls.len;
        let g = self.cfg.gravity;
        let b = &mut self.balls;
        let (px, py, pz) = (&b.position.x[..n], &b.position.y[..n], &b.position.z[..n]);
        let (vx, vy, vz) = (&mut b.velocity.x[..n], &mut b.velocity.y[..n], &mut b.velocity.z[..n]);
        let av = &mut b.angular_velocity;
        let (wx, wy, wz) = (&mut av.x[..n], &mut av.y[..n], &mut av.z[..n]);
        let (fx, fy, fz) = (&mut b.force.x[..n], &mut b.force.y[..n], &mut b.force.z[..n]);
        let (tx, ty, tz) = (&b.torque.x[..n], &b.torque.y[..n], &b.torque.z[..n]);
        let (mass, inv_mass, inv_inertia) = (&b.mass[..n], &b.inv_mass[..n], &b.inv_inertia[..n]);
        let mv = &mut self.mid_velocity;
        let (mvx, mvy, mvz) = (&mut mv.x[..n], &mut mv.y[..n], &mut mv.z[..n]);
        let mw = &mut self.mid_angular_velocity;
        let (mwx, mwy, mwz) = (&mut mw.x[..n], &mut mw.y[..n], &mut mw.z[..n]);
        let mut finite = true;
        for i in 0..n {
            let m = mass[i];
            fx[i] += m * g.x;
            fy[i] += m * g.y;
            fz[i] += m * g.z;
            let im = inv_mass[i] * dt;
            let (dvx, dvy, dvz) = (fx[i] * im, fy[i] * im, fz[i] * im);
            mvx[i] = vx[i] + 0.5 * dvx;
            mvy[i] = vy[i] + 0.5 * dvy;
            mvz[i] = vz[i] + 0.5 * dvz;
            vx[i] += dvx;
            vy[i] += dvy;
            vz[i] += dvz;
            let ii = inv_inertia[i] * dt;
            let (dwx, dwy, dwz) = (tx[i] * ii, ty[i] * ii, tz[i] * ii);
            mwx[i] = wx[i] + 0.5 * dwx;
            mwy[i] = wy[i] + 0.5 * dwy;
            mwz[i] = wz[i] + 0.5 * dwz;
            wx[i] += dwx;
            wy[i] += dwy;
            wz[i] += dwz;
            // One sum per ball: infinite or NaN when any term is (or, harmlessly, on overflow).
            let sum = (px[i] + py[i] + pz[i]) + (vx[i] + vy[i] + vz[i]) + (wx[i] + wy[i] + wz[i]);
            finite &= sum.is_finite();
        }
        finite
    }
}
