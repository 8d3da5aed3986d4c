//! Exact solutions for contact verification.

use std::f64::consts::PI;

/// Force in a chain of `springs` equal linear springs of stiffness `k` in series, shortened by
/// `shortening` in all: k * shortening / springs.
pub fn series_chain_force(k: f64, springs: usize, shortening: f64) -> f64 {
    k * shortening / springs as f64
}

/// Head-on impact on a linear spring of stiffness `k` (effective mass `m_eff`, approach speed
/// `v`): contact lasts half a period, pi sqrt(m_eff / k), and the peak overlap is
/// v sqrt(m_eff / k). Returns (duration, peak overlap).
pub fn linear_impact(m_eff: f64, k: f64, v: f64) -> (f64, f64) {
    let w = (k / m_eff).sqrt();
    (PI / w, v / w)
}

/// Restitution coefficient of a linear spring with a dashpot of critical ratio `beta` that may
/// pull (the free damped oscillator over one half period): e = exp(-pi beta / sqrt(1 - beta^2)).
/// The contact lasts pi / (omega sqrt(1 - beta^2)).
pub fn linear_dashpot_restitution(beta: f64) -> f64 {
    (-PI * beta / (1.0 - beta * beta).sqrt()).exp()
}

/// Contact duration of a damped linear contact (dashpot allowed to pull).
pub fn linear_dashpot_duration(m_eff: f64, k: f64, beta: f64) -> f64 {
    PI / ((k / m_eff).sqrt() * (1.0 - beta * beta).sqrt())
}

/// Restitution coefficient of a Hertzian impact with the Hertz-Mindlin law's normal dashpot of
/// critical ratio `beta` (c_n = 2 beta sqrt(m* k_n), k_n = 2 E* sqrt(R* delta) the tangent
/// stiffness), found by integrating the impact. With x = delta / X and t = tau T, where
/// m X / T^2 = K X^(3/2) (K = 4/3 E* sqrt(R*)) and X / T the approach speed, the equation of
/// motion m delta'' = -K delta^(3/2) - c_n delta' becomes
///
///   x'' = -x^(3/2) - 2 sqrt(3/2) beta x^(1/4) x',   x(0) = 0, x'(0) = 1,
///
/// free of the masses, moduli and speed: e depends on beta alone (the dashpot's x^(1/4) makes
/// it so; Tsuji et al. 1992). Without `tension` the total force is clipped at zero as the law
/// clips it. Classical Runge-Kutta on steps of 1e-4 (the contact lasts about 3.2), the exit
/// found by linear interpolation; the error is below 1e-6 (a test halves the step). A contact
/// still closed at tau = 100 counts as no rebound (e = 0).
pub fn hertz_dashpot_restitution(beta: f64, tension: bool) -> f64 {
    hertz_dashpot_restitution_with_step(beta, tension, 1e-4)
}

fn hertz_dashpot_restitution_with_step(beta: f64, tension: bool, h: f64) -> f64 {
    let c = 2.0 * 1.5f64.sqrt() * beta;
    let accel = |x: f64, v: f64| {
        let x = x.max(0.0);
        let f = x * x.sqrt() + c * x.sqrt().sqrt() * v;
        -(if tension { f } else { f.max(0.0) })
    };
    let (mut x, mut v) = (0.0f64, 1.0f64);
    // An undamped contact lasts about 3.2; a dashpot that pulls can hold the bodies together,
    // creeping towards separation without reaching it: no rebound within 100.
    for _ in 0..(100.0 / h) as usize {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        let nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if nx <= 0.0 && nv < 0.0 {
            // The exit between the two states: the speed there by linear interpolation.
            let s = x / (x - nx);
            return -(v + s * (nv - v));
        }
        (x, v) = (nx, nv);
    }
    0.0
}

/// The critical damping ratio beta of the Hertz-Mindlin law's normal dashpot that gives the
/// restitution coefficient `e` ([`hertz_dashpot_restitution`] inverted by bisection, to 1e-12
/// in beta), or `None` when `e` lies outside what beta in [0, 1) reaches: (e(0.999), 1].
pub fn hertz_damping_for_restitution(e: f64, tension: bool) -> Option<f64> {
    if !(e > 0.0 && e <= 1.0) {
        return None;
    }
    if e == 1.0 {
        return Some(0.0);
    }
    let (mut lo, mut hi) = (0.0f64, 0.999f64);
    if hertz_dashpot_restitution(hi, tension) > e {
        return None;
    }
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if hertz_dashpot_restitution(mid, tension) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Lanczos approximation of the gamma function (g = 7, 9 terms; relative error ~1e-15 for
/// x > 0).
pub fn gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return PI / ((PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = G[0];
    for (k, g) in G.iter().enumerate().skip(1) {
        a += g / (x + k as f64);
    }
    (2.0 * PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Hertz impact (Hertz 1882; Johnson 1985, sec. 11.4): two elastic bodies of effective mass
/// `m_eff`, effective radius `r_eff` and effective modulus `e_star` meeting at speed `v`, with
/// m delta'' = -4/3 E* sqrt(R*) delta^(3/2). Peak overlap
/// delta_max = (15 m v^2 / (16 E* sqrt(R*)))^(2/5) and duration
/// t_c = 2 (delta_max / v) * integral_0^1 (1 - x^(5/2))^(-1/2) dx
///     = (delta_max / v) * (4/5) sqrt(pi) Gamma(2/5) / Gamma(9/10)  (~ 2.9432 delta_max / v).
/// Returns (duration, peak overlap).
pub fn hertz_impact(m_eff: f64, r_eff: f64, e_star: f64, v: f64) -> (f64, f64) {
    let delta = (15.0 * m_eff * v * v / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    let c = 0.8 * PI.sqrt() * gamma(0.4) / gamma(0.9);
    (c * delta / v, delta)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_known_values() {
        assert!((gamma(0.5) - PI.sqrt()).abs() < 1e-14);
        assert!((gamma(5.0) - 24.0).abs() < 1e-12);
        assert!((gamma(0.4) - 2.218_159_543_757_688).abs() < 1e-13);
    }

    #[test]
    fn hertz_duration_constant() {
        // integral_0^1 (1 - x^2.5)^-0.5 dx by the midpoint rule on a substitution that removes
        // the end singularity: x = 1 - s^2.
        let n = 200_000;
        let mut sum = 0.0;
        for k in 0..n {
            let s = (k as f64 + 0.5) / n as f64;
            let x: f64 = 1.0 - s * s;
            sum += 2.0 * s / (1.0 - x.powf(2.5)).sqrt() / n as f64;
        }
        let (t, d) = hertz_impact(1.0, 1.0, 1.0, 1.0);
        assert!((t / d - 2.0 * sum).abs() < 1e-6, "{} vs {}", t / d, 2.0 * sum);
        assert!((t / d - 2.9432).abs() < 1e-4);
    }

    #[test]
    fn restitution_limits() {
        assert_eq!(linear_dashpot_restitution(0.0), 1.0);
        assert!(linear_dashpot_restitution(0.5) < 0.2);
    }

    #[test]
    fn hertz_restitution_is_converged_and_inverts() {
        assert!((hertz_dashpot_restitution(0.0, false) - 1.0).abs() < 1e-10);
        for tension in [false, true] {
            for beta in [0.05, 0.3, 0.7] {
                let e = hertz_dashpot_restitution(beta, tension);
                let finer = hertz_dashpot_restitution_with_step(beta, tension, 5e-5);
                assert!((e - finer).abs() < 1e-6, "beta {beta}: {e} against {finer}");
                let back = hertz_damping_for_restitution(e, tension).unwrap();
                assert!((back - beta).abs() < 1e-9, "{back} against {beta}");
            }
            // More damping, less rebound; letting the dashpot pull takes more.
            assert!(hertz_dashpot_restitution(0.3, tension) < hertz_dashpot_restitution(0.2, tension));
        }
        assert!(hertz_dashpot_restitution(0.3, true) < hertz_dashpot_restitution(0.3, false));
        // The linear spring's rule beta = -ln e / sqrt(pi^2 + ln^2 e) for e = 0.5 gives a
        // Hertzian contact with this dashpot a rebound more than 3% too high.
        let ln = 0.5f64.ln();
        let rule = -ln / (PI * PI + ln * ln).sqrt();
        let e = hertz_dashpot_restitution(rule, false);
        assert!(e > 0.515 && e < 0.6, "{e}");
        assert_eq!(hertz_damping_for_restitution(1.0, false), Some(0.0));
        assert_eq!(hertz_damping_for_restitution(0.0, false), None);
        assert_eq!(hertz_damping_for_restitution(1e-9, false), None);
        assert_eq!(hertz_damping_for_restitution(f64::NAN, true), None);
    }
}
