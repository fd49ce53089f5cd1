//! A linear axis with round tick steps and compact labels.

use super::*;

/// An axis: its range, tick positions and tick formatting. Tick labels show
/// `(v − offset) / 10^exp`.
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) offset: f64,
    /// `offset` as printed in the label.
    pub(super) offset_text: String,
    pub(super) exp: i32,
    pub(super) decimals: usize,
    pub(super) ticks: Vec<f64>,
}

impl Axis {
    /// At most `max_ticks` ticks at multiples of 1, 2 or 5 × 10^k. With
    /// `rescale`, tiny or huge values are shown in units of 10^(3k), and
    /// values with a small span around a large one relative to an offset.
    pub(super) fn new(lo: f64, hi: f64, max_ticks: usize, rescale: bool) -> Self {
        let span = hi - lo;
        let mut offset = 0.0;
        let mut offset_text = String::new();
        let mut exp = 0;
        if rescale {
            let m = lo.abs().max(hi.abs());
            if m > 1e3 * span {
                // Round the middle to the first digit above the span.
                let k = span.log10().floor() as i32 + 1;
                let p = 10f64.powi(k);
                offset = (0.5 * (lo + hi) / p).round() * p;
                offset_text = trim_zeros(&format!(
                    "{:.*}",
                    usize::try_from(-k).unwrap_or(0),
                    offset.abs()
                ));
            }
            let m = (lo - offset).abs().max((hi - offset).abs());
            if m > 0.0 && !(1e-2..1e4).contains(&m) {
                exp = 3 * (m.log10() / 3.0).floor() as i32;
            }
        }
        let scale = 10f64.powi(exp);
        let (a, b) = ((lo - offset) / scale, (hi - offset) / scale);
        let (step, k) = nice_step(a, b, max_ticks);
        let first = (a / step).ceil() as i64;
        let last = (b / step).floor() as i64;
        #[allow(clippy::cast_precision_loss)]
        let ticks = (first..=last)
            .map(|i| i as f64 * step * scale + offset)
            .collect();
        Self {
            lo,
            hi,
            offset,
            offset_text,
            exp,
            decimals: usize::try_from(-k).unwrap_or(0),
            ticks,
        }
    }

    pub(super) fn format(&self, v: f64) -> String {
        let u = (v - self.offset) / 10f64.powi(self.exp);
        let s = format!("{:.*}", self.decimals, u);
        match s.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
            Some(rest) => format!("−{rest}"),
            None => s,
        }
    }

    /// `label` (`name [unit]`) with the offset and scale of the ticks.
    pub(super) fn decorate(&self, label: &str) -> String {
        if self.offset_text.is_empty() && self.exp == 0 {
            return label.to_owned();
        }
        let (name, unit) = match label.rfind(" [") {
            Some(i) if label.ends_with(']') => (&label[..i], &label[i + 2..label.len() - 1]),
            _ => (label, ""),
        };
        let mut name = name.to_owned();
        if !self.offset_text.is_empty() {
            let sign = if self.offset > 0.0 { '−' } else { '+' };
            name = format!("{name} {sign} {}", self.offset_text);
        }
        let unit = if self.exp == 0 {
            unit.to_owned()
        } else {
            format!("10{} {unit}", superscript(self.exp))
                .trim_end()
                .to_owned()
        };
        if unit.is_empty() {
            name
        } else {
            format!("{name} [{unit}]")
        }
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let frac = (v - self.lo) / (self.hi - self.lo);
        let px = f64::from(limit.1 - limit.0) * frac;
        limit.0 + (px + 1e-3).floor().clamp(-1e6, 1e6) as i32
    }

    fn key_points<H: KeyPointHint>(&self, _hint: H) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// The smallest step 1, 2 or 5 × 10^k giving at most `max_ticks` (at
/// least 2) multiples of it in `[a, b]`, with k.
pub(super) fn nice_step(a: f64, b: f64, max_ticks: usize) -> (f64, i32) {
    let max_ticks = max_ticks.max(2) as f64;
    let mut k = ((b - a) / max_ticks).log10().floor() as i32;
    loop {
        for m in [1.0, 2.0, 5.0] {
            let step = m * 10f64.powi(k);
            if (b / step).floor() - (a / step).ceil() + 1.0 <= max_ticks {
                return (step, k);
            }
        }
        k += 1;
    }
}

pub(super) fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

pub(super) fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}
