//! Plain-text tables and number formatting for the human-readable output.

/// Formats a number with six decimals (scientific notation from 1e7 up),
/// without a minus sign on a value that rounds to zero.
#[must_use]
pub fn num(x: f64) -> String {
    let s = if x.is_finite() && x.abs() >= 1e7 {
        format!("{x:.6e}")
    } else {
        format!("{x:.6}")
    };
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => s,
    }
}

/// Renders rows as columns separated by two spaces: the first column
/// left-aligned, the others right-aligned. `header` rows come first, then a
/// rule, then `rows`. Every line ends with a newline and has no trailing
/// spaces.
#[must_use]
pub fn render(header: &[Vec<String>], rows: &[Vec<String>]) -> String {
    let ncols = header.iter().chain(rows).map(Vec::len).max().unwrap_or(0);
    let mut width = vec![0; ncols];
    for row in header.iter().chain(rows) {
        for (k, cell) in row.iter().enumerate() {
            width[k] = width[k].max(cell.chars().count());
        }
    }
    let mut out = String::new();
    let line = |out: &mut String, row: &[String]| {
        let mut text = String::new();
        for (k, w) in width.iter().enumerate() {
            let cell = row.get(k).map_or("", String::as_str);
            let pad = w - cell.chars().count();
            if k > 0 {
                text.push_str("  ");
            }
            if k == 0 {
                text.push_str(cell);
                text.extend(std::iter::repeat_n(' ', pad));
            } else {
                text.extend(std::iter::repeat_n(' ', pad));
                text.push_str(cell);
            }
        }
        out.push_str(text.trim_end());
        out.push('\n');
    };
    for row in header {
        line(&mut out, row);
    }
    if !header.is_empty() {
        let total = width.iter().sum::<usize>() + 2 * ncols.saturating_sub(1);
        out.extend(std::iter::repeat_n('-', total));
        out.push('\n');
    }
    for row in rows {
        line(&mut out, row);
    }
    out
}

/// Turns string slices into an owned table row.
#[must_use]
pub fn row(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|&c| c.to_owned()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers() {
        assert_eq!(num(1.5), "1.500000");
        assert_eq!(num(-1e-9), "0.000000");
        assert_eq!(num(-0.25), "-0.250000");
        assert_eq!(num(2.5e8), "2.500000e8");
    }

    #[test]
    fn aligns_columns() {
        let t = render(
            &[row(&["name", "value"])],
            &[row(&["a", "1.0"]), row(&["long", "-12.25"])],
        );
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "name   value");
        assert_eq!(lines[1], "------------");
        assert_eq!(lines[2], "a        1.0");
        assert_eq!(lines[3], "long  -12.25");
    }
}
