//! Error-against-run-time tables and the one-line JSON verdict of verification runs (the
//! examples' command line, which prints the verdict and exits with it, is the dev-only
//! `dem-cli` crate).

use std::fmt::Write as _;

/// One run of a verification case.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Which variant (e.g. "2D undamped").
    pub variant: String,
    /// Time step (s).
    pub dt: f64,
    /// The time step as a fraction of the critical estimate.
    pub dt_fraction: f64,
    /// Relative error against the exact solution.
    pub error: f64,
    /// Wall-clock time of the run (s).
    pub wall_s: f64,
}

/// Rows of a convergence study, printed with the observed order of convergence
/// p = ln(e_1 / e_2) / ln(dt_1 / dt_2) between successive rows of one variant. The
/// resolution parameter is the time step unless named otherwise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConvergenceTable {
    /// The rows, in the order they were run.
    pub rows: Vec<Row>,
    /// Column headers of the resolution and its relative form ("dt (s)", "dt/crit").
    pub headers: Option<(String, String)>,
}

impl ConvergenceTable {
    /// An empty table over time steps.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty table over another resolution parameter (e.g. a solve ratio).
    pub fn over(parameter: &str, relative: &str) -> Self {
        Self {
            rows: Vec::new(),
            headers: Some((parameter.to_string(), relative.to_string())),
        }
    }

    /// Adds a row.
    pub fn push(&mut self, variant: &str, dt: f64, dt_fraction: f64, error: f64, wall_s: f64) {
        self.rows.push(Row {
            variant: variant.to_string(),
            dt,
            dt_fraction,
            error,
            wall_s,
        });
    }

    /// Observed order of each row against the previous row of the same variant.
    pub fn orders(&self) -> Vec<Option<f64>> {
        (0..self.rows.len())
            .map(|k| {
                let r = &self.rows[k];
                let prev = self.rows[..k].iter().rev().find(|p| p.variant == r.variant)?;
                (prev.error > 0.0 && r.error > 0.0 && prev.dt != r.dt)
                    .then(|| (prev.error / r.error).ln() / (prev.dt / r.dt).ln())
            })
            .collect()
    }

    /// Least-squares slope of ln(error) against ln(dt) over the rows of `variant` whose
    /// `dt_fraction` is at most `max_fraction`: the average observed order, robust to the
    /// scatter of first-order schemes with switching forces.
    pub fn fitted_order(&self, variant: &str, max_fraction: f64) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r.variant == variant && r.dt_fraction <= max_fraction && r.error > 0.0)
            .map(|r| (r.dt.ln(), r.error.ln()))
            .collect();
        linear_fit(&pts).map(|(slope, _)| slope)
    }

    /// Prints the fitted order of every variant over the rows with `dt_fraction` at most
    /// `max_fraction` against the order `expected(variant)`; true when all reach it.
    pub fn check_orders(&self, max_fraction: f64, expected: impl Fn(&str) -> f64) -> bool {
        println!("fitted order over dt/crit <= {max_fraction}:");
        let mut all = true;
        for variant in self.variants() {
            let p = self.fitted_order(&variant, max_fraction).unwrap_or(0.0);
            let want = expected(&variant);
            let ok = p >= want;
            println!(
                "  {variant:<20} {p:.2} (expected >= {want}) {}",
                if ok { "ok" } else { "FAIL" }
            );
            all &= ok;
        }
        all
    }

    /// The distinct variants, in order of appearance.
    pub fn variants(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for r in &self.rows {
            if !v.contains(&r.variant) {
                v.push(r.variant.clone());
            }
        }
        v
    }

    /// The table as aligned text.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let (p, rel) = self
            .headers
            .clone()
            .unwrap_or_else(|| ("dt (s)".to_string(), "dt/crit".to_string()));
        let _ = writeln!(
            s,
            "{:<28} {:>12} {:>8} {:>12} {:>10} {:>7}",
            "variant", p, rel, "rel. error", "wall (s)", "order"
        );
        for (r, p) in self.rows.iter().zip(self.orders()) {
            let order = p.map_or_else(|| "-".to_string(), |p| format!("{p:.2}"));
            let _ = writeln!(
                s,
                "{:<28} {:>12.4e} {:>8.3} {:>12.3e} {:>10.2e} {:>7}",
                r.variant, r.dt, r.dt_fraction, r.error, r.wall_s, order
            );
        }
        s
    }

    /// Total wall time of all rows.
    pub fn wall_s(&self) -> f64 {
        self.rows.iter().map(|r| r.wall_s).sum()
    }
}

/// Least-squares line y = slope x + intercept through `points`; `None` with fewer than two
/// points or no spread in x.
pub fn linear_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = points.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    (sxx > 0.0).then(|| {
        let slope = sxy / sxx;
        (slope, my - slope * mx)
    })
}

/// The last line of a verification run.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// Name of the case.
    pub case: String,
    /// The largest relative error among the checked rows.
    pub max_rel_error: f64,
    /// The tolerance it is checked against.
    pub tolerance: f64,
    /// Wall time of the whole run (s).
    pub wall_s: f64,
    /// Whether every check passed.
    pub pass: bool,
}

impl Verdict {
    /// `{"case": ..., "max_rel_error": ..., "tolerance": ..., "wall_s": ..., "pass": ...}`.
    pub fn json(&self) -> String {
        let case: String = self
            .case
            .chars()
            .flat_map(|c| match c {
                '"' => vec!['\\', '"'],
                '\\' => vec!['\\', '\\'],
                c if c.is_control() => vec![' '],
                c => vec![c],
            })
            .collect();
        let num = |x: f64| {
            if x.is_finite() {
                format!("{x:e}")
            } else {
                "null".to_string()
            }
        };
        format!(
            "{{\"case\": \"{}\", \"max_rel_error\": {}, \"tolerance\": {}, \"wall_s\": {}, \"pass\": {}}}",
            case,
            num(self.max_rel_error),
            num(self.tolerance),
            num(self.wall_s),
            self.pass
        )
    }
}

/// Records one impact from samples of the overlap (positive in contact) at successive times:
/// contact start and end by linear interpolation of the overlap's zero crossings (second-order
/// accurate, unlike counting steps) and the largest overlap sampled.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct ImpactRecorder {
    last: Option<(f64, f64)>,
    /// Interpolated time the overlap became positive.
    pub start: Option<f64>,
    /// Interpolated time it became negative again.
    pub end: Option<f64>,
    /// Largest overlap sampled.
    pub peak_overlap: f64,
}

impl ImpactRecorder {
    /// A recorder that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the overlap at time `t`.
    pub fn sample(&mut self, t: f64, overlap: f64) {
        if let Some((t0, d0)) = self.last {
            let crossing = || t0 + (t - t0) * d0 / (d0 - overlap);
            if self.start.is_none() && d0 <= 0.0 && overlap > 0.0 {
                self.start = Some(crossing());
            } else if self.start.is_some() && self.end.is_none() && d0 > 0.0 && overlap <= 0.0 {
                self.end = Some(crossing());
            }
        }
        self.peak_overlap = self.peak_overlap.max(overlap);
        self.last = Some((t, overlap));
    }

    /// Contact duration, when the contact has ended.
    pub fn duration(&self) -> Option<f64> {
        Some(self.end? - self.start?)
    }
}

/// Relative error |value - exact| / |exact| (absolute when `exact` is 0); infinite when the
/// value is missing.
pub fn relative_error(value: Option<f64>, exact: f64) -> f64 {
    match value {
        Some(v) if exact != 0.0 => ((v - exact) / exact).abs(),
        Some(v) => v.abs(),
        None => f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impact_recorder_interpolates_crossings() {
        let mut r = ImpactRecorder::new();
        // overlap = 1 - (t - 2)^2 sampled every 0.5: zero crossings at t = 1 and t = 3.
        for k in 0..9 {
            let t = 0.5 * k as f64;
            r.sample(t, 1.0 - (t - 2.0) * (t - 2.0));
        }
        assert!((r.start.unwrap() - 1.0).abs() < 1e-12);
        assert!((r.end.unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(r.peak_overlap, 1.0);
        assert!((relative_error(r.duration(), 2.0)).abs() < 1e-12);
        assert_eq!(relative_error(None, 1.0), f64::INFINITY);
    }

    #[test]
    fn second_order_is_detected() {
        let mut t = ConvergenceTable::new();
        t.push("a", 0.1, 1.0, 1e-2, 0.0);
        t.push("b", 0.1, 1.0, 1e-1, 0.0);
        t.push("a", 0.05, 0.5, 2.5e-3, 0.0);
        t.push("b", 0.05, 0.5, 5e-2, 0.0);
        let o = t.orders();
        assert_eq!(o[0], None);
        assert!((o[2].unwrap() - 2.0).abs() < 1e-12);
        assert!((o[3].unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn fitted_order_of_exact_power_law() {
        let mut t = ConvergenceTable::new();
        for k in 0..5 {
            let dt = 0.5f64.powi(k);
            t.push("a", dt, dt, 3.0 * dt.powf(1.5), 0.0);
        }
        assert!((t.fitted_order("a", 1.0).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(t.fitted_order("b", 1.0), None);
        assert_eq!(t.variants(), vec!["a".to_string()]);
    }

    #[test]
    fn linear_fit_of_a_line() {
        let (s, b) = linear_fit(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]).unwrap();
        assert!((s - 2.0).abs() < 1e-15 && (b - 1.0).abs() < 1e-15);
        assert_eq!(linear_fit(&[(1.0, 1.0), (1.0, 2.0)]), None);
        assert_eq!(linear_fit(&[(1.0, 1.0)]), None);
    }

    #[test]
    fn json_has_the_five_fields() {
        let v = Verdict {
            case: "x \"y\"".into(),
            max_rel_error: 1e-3,
            tolerance: 1e-2,
            wall_s: 0.5,
            pass: true,
        };
        assert_eq!(
            v.json(),
            "{\"case\": \"x \\\"y\\\"\", \"max_rel_error\": 1e-3, \"tolerance\": 1e-2, \"wall_s\": 5e-1, \"pass\": true}"
        );
    }
}
