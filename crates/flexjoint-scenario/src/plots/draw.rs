//! Drawing one figure: panels, legends, decimation and ranges.

use super::*;

pub(super) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

pub(super) fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel<'_>],
    (rows, columns): (usize, usize),
    pen: Pen,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let body = root.titled(title, (FONT, TITLE_SIZE))?;
    let areas = body.split_evenly((rows, columns));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, panel, pen)?;
    }
    Ok(())
}

pub(super) fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel<'_>,
    pen: Pen,
) -> DrawResult<DB> {
    let (w, h) = area.dim_in_pixel();
    // Plotting area, approximately: the caption takes about 1.5 of its size.
    let plot_w = f64::from(
        w.saturating_sub(Y_LABEL_AREA + MARGIN + MARGIN_RIGHT)
            .max(50),
    );
    let plot_h = f64::from(
        h.saturating_sub(X_LABEL_AREA + 2 * MARGIN + (1.5 * CAPTION_SIZE) as u32)
            .max(50),
    );

    // Two min/max pairs per pixel column draw the same as every point.
    let max_points = MAX_POINTS.min(4 * plot_w as usize);
    let lines: Vec<Vec<(f64, f64)>> = panel
        .series
        .iter()
        .map(|s| decimate(s.t, s.y, max_points))
        .collect();
    // markers at the ends of the range would be cut in half: pad scatter plots
    let x_pad = if panel.series.iter().any(|s| s.markers) {
        0.03
    } else {
        0.0
    };
    let (x0, x1) = padded(range(lines.iter().flatten().map(|p| p.0)), x_pad);
    let (mut y0, mut y1) = padded(range(lines.iter().flatten().map(|p| p.1)), 0.05);

    // Legend: the corner where it hides the fewest points; if every corner
    // hides some, make room above the data and put it top right.
    let labels: Vec<&str> = panel
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    let legend_font = (FONT, LEGEND_SIZE).into_font();
    let text_w = labels
        .iter()
        .map(|l| legend_font.box_size(l).map_or(0, |b| b.0))
        .max()
        .unwrap_or(0);
    #[allow(clippy::cast_precision_loss)]
    let legend_h = labels.len() as f64 * (LEGEND_SIZE + 4.0) + 14.0;
    let legend_w = f64::from(text_w) + 62.0;
    // with the legend's 10 px margin and a few px of air
    let (fw, fh) = ((legend_w + 14.0) / plot_w, (legend_h + 14.0) / plot_h);
    let position = if labels.is_empty() {
        SeriesLabelPosition::UpperRight
    } else {
        let (pos, hidden) = legend_position(&lines, (x0, x1), (y0, y1), fw, fh);
        if hidden == 0 {
            pos
        } else {
            y1 += fh / (1.0 - fh).max(0.2) * (y1 - y0);
            SeriesLabelPosition::UpperRight
        }
    };
    if y1 <= y0 {
        (y0, y1) = (y0 - 1.0, y0 + 1.0);
    }

    let tick_count = |pixels: f64, spacing: f64| ((pixels / spacing) as usize).clamp(2, 12);
    let xa = Axis::new(x0, x1, tick_count(plot_w, 75.0), false);
    let ya = Axis::new(y0, y1, tick_count(plot_h, 36.0), true);
    let y_label = ya.decorate(&panel.y_label);
    let desc_size = fit_font(&y_label, AXIS_DESC_SIZE, plot_h);

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, CAPTION_SIZE))
        .margin(MARGIN)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(xa.clone(), ya.clone())?;
    let x_fmt = |v: &f64| xa.format(*v);
    let y_fmt = |v: &f64| ya.format(*v);
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(y_label)
        .axis_desc_style((FONT, desc_size))
        .label_style((FONT, TICK_SIZE))
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .bold_line_style(GRID)
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK)
        .draw()?;

    // One pixel in data units (the axes map their range onto size − 1 px).
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let px = (
        (xa.hi - xa.lo) / f64::from(pw.saturating_sub(1).max(1)),
        (ya.hi - ya.lo) / f64::from(ph.saturating_sub(1).max(1)),
    );
    for (i, (series, points)) in panel.series.iter().zip(lines).enumerate() {
        let style = PALETTE[i % PALETTE.len()].stroke_width(pen.width());
        let mut anno = None;
        for &(dx, dy) in pen.offsets() {
            let shifted = points
                .iter()
                .map(move |&(x, y)| (x + dx * px.0, y - dy * px.1));
            anno = Some(if series.markers {
                chart.draw_series(shifted.map(|p| Circle::new(p, 3, style.filled())))?
            } else if series.dashed {
                chart.draw_series(DashedLineSeries::new(shifted, 10, 6, style))?
            } else {
                chart.draw_series(LineSeries::new(shifted, style))?
            });
        }
        if let (Some(anno), false) = (anno, series.label.is_empty()) {
            let style = style.stroke_width(2);
            // The legend sample: 26 px, solid or dashed.
            let [a, b] = if series.dashed {
                [(0, 10), (16, 26)]
            } else {
                [(0, 14), (12, 26)]
            };
            anno.label(series.label.as_str()).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(a.0, 0), (a.1, 0)], style)
                    + PathElement::new(vec![(b.0, 0), (b.1, 0)], style)
            });
        }
    }
    if !labels.is_empty() {
        chart
            .configure_series_labels()
            .position(position)
            .margin(10)
            .legend_area_size(34)
            .label_font((FONT, LEGEND_SIZE))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(170, 170, 170))
            .draw()?;
    }
    Ok(())
}

/// The largest font size up to `size` at which `text` fits in `length` px.
pub(super) fn fit_font(text: &str, size: f64, length: f64) -> f64 {
    let mut s = size;
    while s > 11.0 {
        let w = (FONT, s).into_font().box_size(text).map_or(0, |b| b.0);
        if f64::from(w) <= length {
            break;
        }
        s -= 1.0;
    }
    s
}

/// Picks the legend corner that hides the fewest points, with the count.
/// `fw`, `fh`: legend size as fractions of the plotting area.
pub(super) fn legend_position(
    lines: &[Vec<(f64, f64)>],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    fw: f64,
    fh: f64,
) -> (SeriesLabelPosition, usize) {
    use SeriesLabelPosition as P;
    // (position, u range, v range) in fractions of the area, v upwards.
    let candidates = [
        (P::UpperRight, (1.0 - fw, 1.0), (1.0 - fh, 1.0)),
        (P::UpperLeft, (0.0, fw), (1.0 - fh, 1.0)),
        (P::LowerRight, (1.0 - fw, 1.0), (0.0, fh)),
        (P::LowerLeft, (0.0, fw), (0.0, fh)),
        (
            P::UpperMiddle,
            (0.5 - fw / 2.0, 0.5 + fw / 2.0),
            (1.0 - fh, 1.0),
        ),
        (P::LowerMiddle, (0.5 - fw / 2.0, 0.5 + fw / 2.0), (0.0, fh)),
    ];
    let (sx, sy) = (
        (x1 - x0).max(f64::MIN_POSITIVE),
        (y1 - y0).max(f64::MIN_POSITIVE),
    );
    let mut best = (P::UpperRight, usize::MAX);
    for (pos, (u0, u1), (v0, v1)) in candidates {
        let hidden = lines
            .iter()
            .flatten()
            .filter(|(x, y)| {
                let (u, v) = ((x - x0) / sx, (y - y0) / sy);
                (u0..=u1).contains(&u) && (v0..=v1).contains(&v)
            })
            .count();
        if hidden < best.1 {
            best = (pos, hidden);
        }
    }
    best
}

/// At most about `max_points` finite points of `(t, y)`: the first and the
/// last, and the minimum and the maximum of each of `max_points / 2`
/// consecutive buckets, in order.
pub(super) fn decimate(t: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let finite = |k: &usize| t[*k].is_finite() && y[*k].is_finite();
    if n <= max_points {
        return (0..n).filter(finite).map(|k| (t[k], y[k])).collect();
    }
    let buckets = (max_points / 2).max(1);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    let first = (0..n).find(finite);
    let last = (0..n).rev().find(finite);
    let push = |k: usize, out: &mut Vec<(f64, f64)>| {
        if out.last() != Some(&(t[k], y[k])) {
            out.push((t[k], y[k]));
        }
    };
    if let Some(k) = first {
        push(k, &mut out);
    }
    for b in 0..buckets {
        let mut ext: Option<(usize, usize)> = None;
        for k in (b * n / buckets..(b + 1) * n / buckets).filter(finite) {
            ext = Some(match ext {
                None => (k, k),
                Some((lo, hi)) => (
                    if y[k] < y[lo] { k } else { lo },
                    if y[k] > y[hi] { k } else { hi },
                ),
            });
        }
        if let Some((lo, hi)) = ext {
            push(lo.min(hi), &mut out);
            push(lo.max(hi), &mut out);
        }
    }
    if let Some(k) = last {
        push(k, &mut out);
    }
    out
}

/// Smallest and largest value (`None` if there is none).
pub(super) fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The range padded by `frac` of its span on both sides; a (nearly)
/// constant range by 10 % of its value, or ±1 around zero.
pub(super) fn padded(r: Option<(f64, f64)>, frac: f64) -> (f64, f64) {
    let Some((lo, hi)) = r else { return (0.0, 1.0) };
    let m = lo.abs().max(hi.abs());
    if hi - lo <= 1e-12 * m || hi - lo < f64::MIN_POSITIVE * 1e3 {
        let mid = 0.5 * (lo + hi);
        let pad = if m > f64::MIN_POSITIVE * 1e3 {
            0.1 * m
        } else {
            1.0
        };
        return (mid - pad, mid + pad);
    }
    let pad = frac * (hi - lo);
    (lo - pad, hi + pad)
}
