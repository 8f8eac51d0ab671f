//! Drone dynamics (thesis eq. 4.3–4.11): one semi-implicit Euler step of a point mass with
//! yaw-rotated thrust, quadratic drag and a pitch/yaw-rate camera gimbal.
//!
//! Pure functions over plain data: [`Dynamics`] holds constants derived once from the config,
//! [`DroneState`] the state. No gravity (low-level controllers hold altitude); pitch only turns the
//! camera, never the thrust frame. The step uses the yaw at the start of the step for the thrust
//! rotation, updates velocity before position, and the orientation last (docs/method.md §7). The caller
//! caches `cos`/`sin` of the yaw (see [`DroneState::yaw_cos_sin`]) so that no trigonometry runs
//! when the yaw does not change. Reward, goals and observations are elsewhere.

use crate::config::DynamicsConfig;
use std::f64::consts::PI;

/// Position, velocity (world axes, m and m/s) and camera orientation (rad) of the drone.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DroneState {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// Pitch p, rad, in [−pitch_limit, pitch_limit]; > 0 looks up.
    pub pitch: f64,
    /// Yaw q, rad, in (−π, π]; about +z from +x.
    pub yaw: f64,
}

impl DroneState {
    /// At the origin, at rest, pitch 0, yaw 0: every episode's start.
    pub const START: DroneState = DroneState {
        position: [0.0; 3],
        velocity: [0.0; 3],
        pitch: 0.0,
        yaw: 0.0,
    };

    /// `(cos q, sin q)`, the cache [`Dynamics::step`] expects.
    pub fn yaw_cos_sin(&self) -> (f64, f64) {
        let (s, c) = self.yaw.sin_cos();
        (c, s)
    }
}

/// Constants of the step, derived once from [`DynamicsConfig`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics {
    dt: f64,
    /// λ_max / m, m/s² per unit of action.
    thrust_accel: f64,
    /// ½·ρ·C_d·A / m, 1/m: drag deceleration is this times |v|².
    drag_accel: f64,
    /// r_max·Δt, rad per unit of action per step.
    rate_step: f64,
    pitch_limit: f64,
}

impl Dynamics {
    pub fn new(c: &DynamicsConfig) -> Self {
        Self {
            dt: c.dt,
            thrust_accel: c.max_thrust / c.mass,
            drag_accel: 0.5 * c.air_density * c.drag_coefficient * c.area / c.mass,
            rate_step: c.max_rate * c.dt,
            pitch_limit: c.pitch_limit,
        }
    }

    /// Terminal speed under full thrust along one axis, m/s: √(λ_max / (½ρC_dA)).
    pub fn terminal_speed(&self) -> f64 {
        (self.thrust_accel / self.drag_accel).sqrt()
    }

    /// Advance `s` by one step under `action` = `[x_thrust, y_thrust, z_thrust, p_r, q_r]`, each
    /// already clipped to [−1, 1]. `yaw_cs` is `(cos q, sin q)` of `s.yaw` on entry and is updated
    /// to the new yaw (recomputed only if the yaw changed).
    #[inline]
    pub fn step(&self, s: &mut DroneState, yaw_cs: &mut (f64, f64), action: &[f64; 5]) {
        let (c, sn) = *yaw_cs;
        // eq. 4.3–4.4: thrust in the yaw-rotated local frame.
        let fx = self.thrust_accel * (c * action[0] - sn * action[1]);
        let fy = self.thrust_accel * (sn * action[0] + c * action[1]);
        let fz = self.thrust_accel * action[2];
        // eq. 4.5: drag ½ρ|v|²C_dA against v, i.e. k·|v|·v.
        let v = s.velocity;
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let k = self.drag_accel * speed;
        // eq. 4.6–4.8: a = (F_thr − F_drag)/m; v ← v + aΔt; pos ← pos + vΔt.
        let dt = self.dt;
        s.velocity = [
            v[0] + (fx - k * v[0]) * dt,
            v[1] + (fy - k * v[1]) * dt,
            v[2] + (fz - k * v[2]) * dt,
        ];
        for i in 0..3 {
            s.position[i] += s.velocity[i] * dt;
        }
        // eq. 4.9–4.11: or ← or + r_max·[0, p_r, q_r]·Δt; pitch clamped, yaw wrapped (ours).
        s.pitch = (s.pitch + self.rate_step * action[3]).clamp(-self.pitch_limit, self.pitch_limit);
        if action[4] != 0.0 {
            s.yaw = wrap_angle(s.yaw + self.rate_step * action[4]);
            *yaw_cs = s.yaw_cos_sin();
        }
    }
}

/// Wrap an angle to (−π, π]. Exact for inputs within one turn of the interval, which is all a
/// step can produce (|Δq| ≤ r_max·Δt).
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > PI {
        a - 2.0 * PI
    } else if a <= -PI {
        a + 2.0 * PI
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn thesis() -> Dynamics {
        Dynamics::new(&DynamicsConfig::default())
    }

    fn step(d: &Dynamics, s: &mut DroneState, a: [f64; 5]) {
        let mut cs = s.yaw_cos_sin();
        d.step(s, &mut cs, &a);
    }

    const DT: f64 = 1.0 / 30.0;

    #[test]
    fn first_step_forward_thrust_at_yaw_0() {
        // From rest: a = 30 m/s², v = 30·Δt = 1, x = v·Δt = 1/30.
        let d = thesis();
        let mut s = DroneState::START;
        step(&d, &mut s, [1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((s.velocity[0] - 1.0).abs() < 1e-12);
        assert_eq!(&s.velocity[1..], &[0.0, 0.0]);
        assert!((s.position[0] - DT).abs() < 1e-12);
        assert_eq!((s.pitch, s.yaw), (0.0, 0.0));
    }

    #[test]
    fn second_step_applies_drag() {
        // Step 2 from v = 1: drag deceleration k·|v|² = ½·1.204·0.8·0.04 = 0.019264 m/s²,
        // v = 1 + (30 − 0.019264)/30 = 1.9993578666…, x = 1/30 + v/30.
        let d = thesis();
        let mut s = DroneState::START;
        step(&d, &mut s, [1.0, 0.0, 0.0, 0.0, 0.0]);
        step(&d, &mut s, [1.0, 0.0, 0.0, 0.0, 0.0]);
        let v = 1.0 + (30.0 - 0.019264) / 30.0;
        assert!((s.velocity[0] - v).abs() < 1e-12, "{}", s.velocity[0]);
        assert!((s.position[0] - (DT + v * DT)).abs() < 1e-12);
    }

    #[test]
    fn thrust_at_yaw_pi_2_points_along_y() {
        // At yaw π/2 the local x axis is world +y; local y is world −x.
        let d = thesis();
        let mut s = DroneState {
            yaw: FRAC_PI_2,
            ..DroneState::START
        };
        step(&d, &mut s, [1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(s.velocity[0].abs() < 1e-12);
        assert!((s.velocity[1] - 1.0).abs() < 1e-12);
        let mut s = DroneState {
            yaw: FRAC_PI_2,
            ..DroneState::START
        };
        step(&d, &mut s, [0.0, 0.5, 0.0, 0.0, 0.0]);
        assert!((s.velocity[0] + 0.5).abs() < 1e-12);
        assert!(s.velocity[1].abs() < 1e-12);
    }

    #[test]
    fn pitch_does_not_tilt_thrust_and_yaw_does_not_touch_vertical() {
        let d = thesis();
        let a = [0.3, -0.7, 0.9, 0.0, 0.0];
        let mut flat = DroneState::START;
        let mut pitched = DroneState {
            pitch: 1.2,
            ..DroneState::START
        };
        step(&d, &mut flat, a);
        step(&d, &mut pitched, a);
        assert_eq!(flat.velocity, pitched.velocity);
        assert_eq!(flat.position, pitched.position);
        for yaw in [0.5, -2.0, 3.0] {
            let mut yawed = DroneState {
                yaw,
                ..DroneState::START
            };
            step(&d, &mut yawed, a);
            assert_eq!(yawed.velocity[2], flat.velocity[2]);
            // Yaw rotates the horizontal thrust: same magnitude, rotated by `yaw`.
            let h = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1]).sqrt();
            assert!((h(yawed.velocity) - h(flat.velocity)).abs() < 1e-12);
            let angle = yawed.velocity[1].atan2(yawed.velocity[0])
                - flat.velocity[1].atan2(flat.velocity[0]);
            assert!(
                (wrap_angle(angle) - yaw).abs() < 1e-12,
                "yaw {yaw}: {angle}"
            );
        }
    }

    #[test]
    fn rates_turn_pitch_and_yaw_with_clamp_and_wrap() {
        let d = thesis();
        let mut s = DroneState::START;
        step(&d, &mut s, [0.0, 0.0, 0.0, 1.0, -0.5]);
        // r_max·Δt = (π/2)/30 per unit.
        assert!((s.pitch - FRAC_PI_2 / 30.0).abs() < 1e-15);
        assert!((s.yaw + 0.5 * FRAC_PI_2 / 30.0).abs() < 1e-15);
        assert_eq!(s.position, [0.0; 3]);
        // Pitch saturates at the gimbal limit.
        for _ in 0..40 {
            step(&d, &mut s, [0.0, 0.0, 0.0, 1.0, 0.0]);
        }
        assert_eq!(s.pitch, FRAC_PI_2);
        // Yaw wraps to (−π, π].
        let mut s = DroneState {
            yaw: PI - 0.01,
            ..DroneState::START
        };
        step(&d, &mut s, [0.0, 0.0, 0.0, 0.0, 1.0]);
        assert!((s.yaw - (PI - 0.01 + FRAC_PI_2 / 30.0 - 2.0 * PI)).abs() < 1e-12);
        assert!(s.yaw > -PI && s.yaw <= PI);
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn yaw_cache_tracks_the_yaw() {
        let d = thesis();
        let mut s = DroneState::START;
        let mut cs = s.yaw_cos_sin();
        for i in 0..100 {
            let q = if i % 3 == 0 { 0.0 } else { 0.8 };
            d.step(&mut s, &mut cs, &[0.5, 0.2, 0.0, 0.0, q]);
            let (c, sn) = s.yaw_cos_sin();
            assert_eq!(cs, (c, sn));
        }
    }

    #[test]
    fn terminal_speed_under_full_forward_thrust() {
        // The method's derived check (docs/method.md §7): √(30 / (½·1.204·0.8·0.04)) ≈ 39.46 m/s.
        let d = thesis();
        let expected = (30.0f64 / (0.5 * 1.204 * 0.8 * 0.04)).sqrt();
        assert!((d.terminal_speed() - expected).abs() < 1e-12);
        assert!((expected - 39.5).abs() < 0.05);
        let mut s = DroneState::START;
        for _ in 0..30 * 60 {
            step(&d, &mut s, [1.0, 0.0, 0.0, 0.0, 0.0]);
        }
        assert!((s.velocity[0] - expected).abs() < 1e-6, "{}", s.velocity[0]);
    }
}
