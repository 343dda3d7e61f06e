//! How numbers look in the report: three significant digits everywhere,
//! intervals as `[lo, hi]`, spreads as `mean ± sd`, and Markdown tables.

use crate::analysis::scaling::{Interval, Spread};

/// Three significant digits: plain decimals for magnitudes in [0.01, 1e4),
/// otherwise `1.92e-3`; "-" for a missing or non-finite value.
pub fn sig3(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    // the exponent after rounding to 3 digits (9.996 -> 10.0)
    let e = format!("{a:.2e}");
    let exp: i32 = e
        .split_once('e')
        .and_then(|(_, x)| x.parse().ok())
        .unwrap_or(0);
    if (-2..4).contains(&exp) {
        let decimals = (2 - exp).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

/// [`sig3`] of an optional value.
pub fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), sig3)
}

/// `[lo, hi]`.
pub fn interval(i: Option<Interval>) -> String {
    match i {
        Some(i) => format!("[{}, {}]", sig3(i.lo), sig3(i.hi)),
        None => "-".into(),
    }
}

/// `mean ± sd (n)`; a single value has no sd.
pub fn mean_sd(s: Option<Spread>) -> String {
    match s {
        None => "-".into(),
        Some(s) if s.n == 1 => format!("{} (1)", sig3(s.mean)),
        Some(s) => format!("{} ± {} ({})", sig3(s.mean), sig3(s.sd), s.n),
    }
}

/// A Markdown table.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    pub fn row<S: Into<String>>(&mut self, cells: impl IntoIterator<Item = S>) {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table as Markdown (a `|` in a cell is escaped), with a blank
    /// line after it.
    pub fn render(&self) -> String {
        let cell = |s: &String| s.replace('|', "\\|");
        let line = |cells: &[String]| {
            let v: Vec<String> = cells.iter().map(cell).collect();
            format!("| {} |\n", v.join(" | "))
        };
        let mut out = line(&self.header);
        out.push_str(&format!("|{}\n", "---|".repeat(self.header.len())));
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out.push('\n');
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(1.92e-3), "1.92e-3");
        assert_eq!(sig3(4.9149), "4.91");
        assert_eq!(sig3(0.96), "0.960");
        assert_eq!(sig3(0.0123), "0.0123");
        assert_eq!(sig3(123.45), "123");
        assert_eq!(sig3(9.996), "10.0");
        assert_eq!(sig3(9999.6), "1.00e4");
        assert_eq!(sig3(-2.5e6), "-2.50e6");
        assert_eq!(sig3(f64::NAN), "-");
        assert_eq!(
            interval(Some(Interval { lo: 4.5, hi: 5.123 })),
            "[4.50, 5.12]"
        );
    }

    #[test]
    fn tables_render_and_escape() {
        let mut t = Table::new(["a", "b"]);
        t.row(["1", "x|y"]);
        assert_eq!(t.render(), "| a | b |\n|---|---|\n| 1 | x\\|y |\n\n");
    }
}
