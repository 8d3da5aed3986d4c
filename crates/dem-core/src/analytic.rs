//! Exact solutions used to verify the integrators and damping.

use std::f64::consts::FRAC_PI_2;

/// Undamped mass on a spring about an equilibrium: u'' = -omega^2 u, with u(0) = `u0`,
/// u'(0) = `v0`. Returns (u, u') at `t`.
pub fn harmonic(u0: f64, v0: f64, omega: f64, t: f64) -> (f64, f64) {
    let (s, c) = (omega * t).sin_cos();
    (u0 * c + v0 / omega * s, -u0 * omega * s + v0 * c)
}

/// Mass on a spring under local damping (Cundall 1987), released from rest at `u0` from the
/// equilibrium: m u'' = F - alpha |F| sign(u'), F = -k u. Moving towards the equilibrium the
/// force is scaled by (1 - alpha), moving away by (1 + alpha), so the motion is a chain of
/// quarter cycles of frequency omega sqrt(1 - alpha) and omega sqrt(1 + alpha), and each swing
/// from rest to rest multiplies the amplitude by sqrt((1 - alpha) / (1 + alpha)).
/// Returns (u, u') at `t`.
pub fn locally_damped_from_rest(u0: f64, omega: f64, alpha: f64, t: f64) -> (f64, f64) {
    assert!((0.0..1.0).contains(&alpha), "alpha must lie in [0, 1)");
    let w_in = omega * (1.0 - alpha).sqrt();
    let w_out = omega * (1.0 + alpha).sqrt();
    let (mut amp, mut sign, mut tau) = (u0.abs(), u0.signum(), t.max(0.0));
    loop {
        // Towards the equilibrium from rest at sign * amp.
        let t_in = FRAC_PI_2 / w_in;
        if tau <= t_in {
            let (s, c) = (w_in * tau).sin_cos();
            return (sign * amp * c, -sign * amp * w_in * s);
        }
        tau -= t_in;
        let speed = amp * w_in;
        // Away from it, to rest on the other side.
        let t_out = FRAC_PI_2 / w_out;
        if tau <= t_out {
            let (s, c) = (w_out * tau).sin_cos();
            return (-sign * speed / w_out * s, -sign * speed * c);
        }
        tau -= t_out;
        amp = speed / w_out;
        sign = -sign;
        if amp == 0.0 {
            return (0.0, 0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_limit_matches_harmonic() {
        for &t in &[0.0, 0.3, 1.7, 4.0, 11.0] {
            let (a, va) = locally_damped_from_rest(2.0, 1.3, 0.0, t);
            let (b, vb) = harmonic(2.0, 0.0, 1.3, t);
            assert!((a - b).abs() < 1e-12 && (va - vb).abs() < 1e-12, "t = {t}");
        }
    }

    #[test]
    fn damped_amplitude_ratio_per_half_cycle() {
        let (omega, alpha): (f64, f64) = (1.0, 0.2);
        let half = FRAC_PI_2 / (omega * (1.0 - alpha).sqrt()) + FRAC_PI_2 / (omega * (1.0 + alpha).sqrt());
        let (u, v) = locally_damped_from_rest(1.0, omega, alpha, half);
        let ratio = ((1.0 - alpha) / (1.0 + alpha)).sqrt();
        assert!((u + ratio).abs() < 1e-12);
        assert!(v.abs() < 1e-12);
    }
}
