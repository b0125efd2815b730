//! The tray drive (Eq. 5): v_tray(t) = (2 pi A nu sin(2 pi nu t), 0), along x.

use core::f64::consts::PI;

/// Tray velocity along x at step n, cm/s. Time is `n * dt`, never a running sum.
#[inline]
pub fn tray_velocity(amplitude: f64, frequency: f64, dt: f64, n: u64) -> f64 {
    let t = n as f64 * dt;
    2.0 * PI * amplitude * frequency * libm::sin(2.0 * PI * frequency * t)
}
