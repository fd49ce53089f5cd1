//! Figures of a run: line plots of a [`Trace`] as PNG and SVG.
//!
//! Text is drawn with DejaVu Sans embedded in the binary (see
//! `assets/DejaVuSans-LICENSE.txt`), so the figures render the same on a
//! machine without any system font. [`write_plots`] writes the standard
//! figures of a run; [`Panel`], [`Series`], [`plot_series`], [`plot_grid`]
//! and [`write_figure`] draw any other figure of time series in the same
//! style.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use crate::trace::Trace;

/// DejaVu Sans, registered with plotters as the `sans-serif` family.
static FONT_DATA: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

/// Figure width, px.
const WIDTH: u32 = 1200;
/// Height of one row of panels, px.
const ROW_HEIGHT: u32 = 330;
/// Largest number of points drawn per line (min/max decimation beyond).
const MAX_POINTS: usize = 4000;

const TITLE_SIZE: f64 = 26.0;
const CAPTION_SIZE: f64 = 21.0;
const AXIS_DESC_SIZE: f64 = 18.0;
const TICK_SIZE: f64 = 16.0;
const LEGEND_SIZE: f64 = 16.0;
/// How lines are stroked: SVG strokes 2 px wide; the bitmap backend fills
/// wide lines as one polygon per path, which leaves stray slivers on noisy
/// data, so PNG lines are four anti-aliased 1 px lines offset by 0/1 px
/// (a 2 × 2 px pen).
#[derive(Debug, Clone, Copy)]
enum Pen {
    Svg,
    Bitmap,
}

impl Pen {
    fn width(self) -> u32 {
        match self {
            Self::Svg => 2,
            Self::Bitmap => 1,
        }
    }

    fn offsets(self) -> &'static [(f64, f64)] {
        match self {
            Self::Svg => &[(0.0, 0.0)],
            Self::Bitmap => &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)],
        }
    }
}

const MARGIN: u32 = 12;
const MARGIN_RIGHT: u32 = 28;
const X_LABEL_AREA: u32 = 56;
const Y_LABEL_AREA: u32 = 100;

/// Line colours, in series order (Okabe–Ito, readable by colour-blind
/// readers and in greyscale print together with the dashes).
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
];
const GRID: RGBColor = RGBColor(225, 225, 225);

/// Why a figure could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The embedded font could not be registered with plotters.
    #[error("the embedded font DejaVuSans.ttf cannot be loaded")]
    Font,
    /// The file name ends neither in `.png` nor in `.svg`.
    #[error("{}: cannot write: not a .png or .svg file", path.display())]
    Format {
        /// The file.
        path: PathBuf,
    },
    /// Drawing into the file, or creating its directory, failed.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// The plotting backend's or the operating system's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

impl PlotError {
    fn write(path: &Path, e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Self::Write {
            path: path.to_path_buf(),
            source: Box::new(e),
        }
    }
}

/// One line of a [`Panel`].
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// Legend text (an empty label leaves the line out of the legend).
    pub label: String,
    /// Abscissae (time, s, for the figures of [`write_plots`]).
    pub t: &'a [f64],
    /// Ordinates, as many as `t`. Non-finite points are skipped.
    pub y: &'a [f64],
    /// Dashed instead of solid (for references and estimates).
    pub dashed: bool,
}

impl<'a> Series<'a> {
    /// A solid line.
    #[must_use]
    pub fn solid(label: impl Into<String>, t: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            label: label.into(),
            t,
            y,
            dashed: false,
        }
    }

    /// A dashed line.
    #[must_use]
    pub fn dashed(label: impl Into<String>, t: &'a [f64], y: &'a [f64]) -> Self {
        Self {
            dashed: true,
            ..Self::solid(label, t, y)
        }
    }
}

/// One subplot: a caption, axis labels and its lines, coloured in order
/// blue, vermillion, green, purple, orange, sky blue, black.
#[derive(Debug, Clone)]
pub struct Panel<'a> {
    /// Caption above the plot.
    pub title: String,
    /// Label of the x axis, `t [s]` by [`Panel::new`].
    pub x_label: String,
    /// Label of the y axis with its unit, e.g. `q1 position [rad]`. When
    /// the ticks are scaled or offset, the label says so: `[10⁻³ rad]`,
    /// `q1 position − 0.05 [m]`.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series<'a>>,
}

impl<'a> Panel<'a> {
    /// A panel over time (`x_label` = `t [s]`).
    #[must_use]
    pub fn new(
        title: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series<'a>>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: "t [s]".to_owned(),
            y_label: y_label.into(),
            series,
        }
    }
}

/// Registers the embedded font once.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    if *REGISTERED.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_DATA).is_ok()) {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// Draws `panels` stacked vertically, one per row, into `path`: a PNG or
/// an SVG file by its extension.
///
/// # Errors
/// A [`PlotError`] naming `path` if it has another extension or cannot be
/// written.
pub fn plot_series(path: &Path, title: &str, panels: &[Panel<'_>]) -> Result<(), PlotError> {
    plot_grid(path, title, panels, 1)
}

/// Draws `panels` row by row, `columns` per row, into `path`: a PNG or an
/// SVG file by its extension. The figure is 1200 px wide and 330 px high
/// per row plus the title.
///
/// # Errors
/// [`PlotError::Format`] if `path` has another extension,
/// [`PlotError::Write`] naming it if it cannot be written.
pub fn plot_grid(
    path: &Path,
    title: &str,
    panels: &[Panel<'_>],
    columns: usize,
) -> Result<(), PlotError> {
    ensure_font()?;
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let size = (
        WIDTH,
        u32::try_from(rows).unwrap_or(u32::MAX / ROW_HEIGHT) * ROW_HEIGHT + 60,
    );
    match path.extension().and_then(|e| e.to_str()) {
        Some("png") => {
            let fail = |e| PlotError::write(path, e);
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw_figure(&root, title, panels, (rows, columns), Pen::Bitmap).map_err(fail)?;
            root.present().map_err(fail)
        }
        Some("svg") => {
            let fail = |e| PlotError::write(path, e);
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw_figure(&root, title, panels, (rows, columns), Pen::Svg).map_err(fail)?;
            root.present().map_err(fail)
        }
        _ => Err(PlotError::Format {
            path: path.to_path_buf(),
        }),
    }
}

/// Writes `dir/stem.png` and `dir/stem.svg` with [`plot_grid`] (`dir`
/// created if needed) and returns their paths.
///
/// # Errors
/// A [`PlotError`] naming the file that cannot be written.
pub fn write_figure(
    dir: &Path,
    stem: &str,
    title: &str,
    panels: &[Panel<'_>],
    columns: usize,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError::write(dir, e))?;
    let mut paths = Vec::with_capacity(2);
    for ext in ["png", "svg"] {
        let p = dir.join(format!("{stem}.{ext}"));
        plot_grid(&p, title, panels, columns)?;
        paths.push(p);
    }
    Ok(paths)
}

/// Writes the figures of a run into `dir` (created if needed), each as PNG
/// and SVG, one row per joint, `title` (the scenario name) on top:
///
/// - `position`: link position `q` and reference `q_d`;
/// - `tracking_error`: `q − q_d`;
/// - `deflection`: joint deflection `θ/N − q`;
/// - `torque`: motor torque `τ`;
///
/// and with observer columns:
///
/// - `estimate_position`: `q` and its estimate `q_hat`, and the error
///   `q_hat − q` (two panels per row);
/// - `estimate_velocity`: `q_dot` and `q_dot_hat`, and the error;
/// - `estimate_disturbance`: the disturbance estimate `sigma_hat`, with the
///   true `sigma` and the error when the trace has a `sigma` column.
///
/// Returns the paths written.
///
/// # Errors
/// A [`PlotError`] naming the file that cannot be written.
pub fn write_plots(dir: &Path, trace: &Trace, title: &str) -> Result<Vec<PathBuf>, PlotError> {
    let names = trace.joint_names();
    let joints = 0..names.len();
    let t = trace.t.as_slice();
    let col = |name: &str, j: usize| trace.column(name, j).unwrap_or(&[]);
    let diff = |a: &str, b: &str, j: usize| -> Vec<f64> {
        col(a, j)
            .iter()
            .zip(col(b, j))
            .map(|(x, y)| x - y)
            .collect()
    };
    let mut paths = Vec::new();
    let mut figure =
        |stem: &str, what: &str, panels: &[Panel<'_>], columns: usize| -> Result<(), PlotError> {
            paths.extend(write_figure(
                dir,
                stem,
                &format!("{title} — {what}"),
                panels,
                columns,
            )?);
            Ok(())
        };

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: link position q and reference q_d", names[j]),
                format!("{} position [{}]", names[j], trace.unit("q", j)),
                vec![
                    Series::solid("q", t, col("q", j)),
                    Series::dashed("q_d (reference)", t, col("q_d", j)),
                ],
            )
        })
        .collect();
    figure("position", "link position", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: link velocity q_dot and reference q_d_dot", names[j]),
                format!("{} velocity [{}]", names[j], trace.unit("q_dot", j)),
                vec![
                    Series::solid("q_dot", t, col("q_dot", j)),
                    Series::dashed("q_d_dot (reference)", t, col("q_d_dot", j)),
                ],
            )
        })
        .collect();
    figure("velocity", "link velocity", &panels, 1)?;

    let errors: Vec<Vec<f64>> = joints.clone().map(|j| diff("q", "q_d", j)).collect();
    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: tracking error q − q_d", names[j]),
                format!("{} tracking error [{}]", names[j], trace.unit("q", j)),
                vec![Series::solid("q − q_d", t, &errors[j])],
            )
        })
        .collect();
    figure("tracking_error", "tracking error", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: joint deflection θ/N − q", names[j]),
                format!("{} deflection [{}]", names[j], trace.unit("deflection", j)),
                vec![Series::solid("θ/N − q", t, col("deflection", j))],
            )
        })
        .collect();
    figure("deflection", "joint deflection", &panels, 1)?;

    let panels: Vec<Panel<'_>> = joints
        .clone()
        .map(|j| {
            Panel::new(
                format!("{}: motor torque τ", names[j]),
                format!("{} torque [{}]", names[j], trace.unit("tau", j)),
                vec![Series::solid("τ", t, col("tau", j))],
            )
        })
        .collect();
    figure("torque", "motor torque", &panels, 1)?;

    if !trace.has_observer() {
        return Ok(paths);
    }

    // (stem, figure title, true column, estimate column, quantity, true label, estimate label);
    // hats and dots are spelt as in the CSV columns: combining accents are not typeset.
    let estimates = [
        (
            "estimate_position",
            "position estimate",
            "q",
            "q_hat",
            "position",
            "q",
            "q_hat",
        ),
        (
            "estimate_velocity",
            "velocity estimate",
            "q_dot",
            "q_dot_hat",
            "velocity",
            "q_dot",
            "q_dot_hat",
        ),
    ];
    for (stem, what, truth, est, quantity, tl, el) in estimates {
        let errors: Vec<Vec<f64>> = joints.clone().map(|j| diff(est, truth, j)).collect();
        let panels: Vec<Panel<'_>> = joints
            .clone()
            .flat_map(|j| {
                let unit = trace.unit(truth, j);
                [
                    Panel::new(
                        format!("{}: {quantity} {tl} and estimate {el}", names[j]),
                        format!("{} {quantity} [{unit}]", names[j]),
                        vec![
                            Series::solid(format!("{tl} (true)"), t, col(truth, j)),
                            Series::dashed(format!("{el} (observer)"), t, col(est, j)),
                        ],
                    ),
                    Panel::new(
                        format!("{}: {quantity} estimation error {el} − {tl}", names[j]),
                        format!("{} {quantity} error [{unit}]", names[j]),
                        vec![Series::solid(format!("{el} − {tl}"), t, &errors[j])],
                    ),
                ]
            })
            .collect();
        figure(stem, what, &panels, 2)?;
    }

    // A true disturbance column, if the trace records one, is the reference.
    let with_truth = joints.clone().all(|j| trace.column("sigma", j).is_some());
    let errors: Vec<Vec<f64>> = if with_truth {
        joints
            .clone()
            .map(|j| diff("sigma_hat", "sigma", j))
            .collect()
    } else {
        Vec::new()
    };
    let panels: Vec<Panel<'_>> = joints
        .clone()
        .flat_map(|j| {
            let unit = trace.unit("sigma_hat", j);
            let y_label = format!("{} disturbance [{unit}]", names[j]);
            if with_truth {
                vec![
                    Panel::new(
                        format!("{}: disturbance sigma and estimate sigma_hat", names[j]),
                        y_label,
                        vec![
                            Series::solid("sigma (true)", t, col("sigma", j)),
                            Series::dashed("sigma_hat (observer)", t, col("sigma_hat", j)),
                        ],
                    ),
                    Panel::new(
                        format!(
                            "{}: disturbance estimation error sigma_hat − sigma",
                            names[j]
                        ),
                        format!("{} disturbance error [{unit}]", names[j]),
                        vec![Series::solid("sigma_hat − sigma", t, &errors[j])],
                    ),
                ]
            } else {
                vec![Panel::new(
                    format!("{}: disturbance estimate sigma_hat", names[j]),
                    y_label,
                    vec![Series::solid(
                        "sigma_hat (observer)",
                        t,
                        col("sigma_hat", j),
                    )],
                )]
            }
        })
        .collect();
    figure(
        "estimate_disturbance",
        "disturbance estimate",
        &panels,
        if with_truth { 2 } else { 1 },
    )?;
    Ok(paths)
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_figure<DB: DrawingBackend>(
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

fn draw_panel<DB: DrawingBackend>(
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
    let (x0, x1) = padded(range(lines.iter().flatten().map(|p| p.0)), 0.0);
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
            anno = Some(if series.dashed {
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
fn fit_font(text: &str, size: f64, length: f64) -> f64 {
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
fn legend_position(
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
fn decimate(t: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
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
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The range padded by `frac` of its span on both sides; a (nearly)
/// constant range by 10 % of its value, or ±1 around zero.
fn padded(r: Option<(f64, f64)>, frac: f64) -> (f64, f64) {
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

/// An axis: its range, tick positions and tick formatting. Tick labels show
/// `(v − offset) / 10^exp`.
#[derive(Debug, Clone)]
struct Axis {
    lo: f64,
    hi: f64,
    offset: f64,
    /// `offset` as printed in the label.
    offset_text: String,
    exp: i32,
    decimals: usize,
    ticks: Vec<f64>,
}

impl Axis {
    /// At most `max_ticks` ticks at multiples of 1, 2 or 5 × 10^k. With
    /// `rescale`, tiny or huge values are shown in units of 10^(3k), and
    /// values with a small span around a large one relative to an offset.
    fn new(lo: f64, hi: f64, max_ticks: usize, rescale: bool) -> Self {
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

    fn format(&self, v: f64) -> String {
        let u = (v - self.offset) / 10f64.powi(self.exp);
        let s = format!("{:.*}", self.decimals, u);
        match s.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
            Some(rest) => format!("−{rest}"),
            None => s,
        }
    }

    /// `label` (`name [unit]`) with the offset and scale of the ticks.
    fn decorate(&self, label: &str) -> String {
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
fn nice_step(a: f64, b: f64, max_ticks: usize) -> (f64, i32) {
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

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

fn superscript(n: i32) -> String {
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

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};
    use std::time::Instant;

    use super::*;
    use crate::{build, run, write_outputs, RunOutput, Scenario};

    /// (figure, its y labels after the joint name)
    const BASIC: [(&str, &str); 5] = [
        ("position", "position"),
        ("velocity", "velocity"),
        ("tracking_error", "tracking error"),
        ("deflection", "deflection"),
        ("torque", "torque"),
    ];
    const OBSERVER: [(&str, &str); 3] = [
        ("estimate_position", "position error"),
        ("estimate_velocity", "velocity error"),
        ("estimate_disturbance", "disturbance"),
    ];

    fn scenario(file: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../robots/rcmm/scenarios")
            .join(file)
    }

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("flexjoint-plots-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn run_file(file: &str, overrides: &[&str]) -> (crate::Built, RunOutput) {
        let overrides: Vec<String> = overrides.iter().map(|s| (*s).to_owned()).collect();
        let (s, dir) = Scenario::from_file(&scenario(file), &overrides).unwrap();
        let mut b = build(s, &dir, file).unwrap();
        let out = run(&mut b, &mut |_| {}).unwrap();
        assert!(out.error.is_none(), "{:?}", out.error);
        (b, out)
    }

    fn check_figures(dir: &Path, figures: &[(&str, &str)], paths: &[PathBuf]) {
        for (stem, y_label) in figures {
            let png = dir.join(format!("{stem}.png"));
            let svg = dir.join(format!("{stem}.svg"));
            assert!(
                paths.contains(&png) && paths.contains(&svg),
                "{stem} not returned: {paths:?}"
            );
            let bytes = std::fs::read(&png).unwrap();
            assert!(
                bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
                "{}: not a PNG",
                png.display()
            );
            assert!(
                bytes.len() > 10_000,
                "{}: {} bytes",
                png.display(),
                bytes.len()
            );
            let text = std::fs::read_to_string(&svg).unwrap();
            assert!(text.contains("<svg"), "{}: not an SVG", svg.display());
            assert!(text.contains("t [s]"), "{}: no x label", svg.display());
            for joint in ["q1", "q2", "d3"] {
                let label = format!("{joint} {y_label}");
                assert!(text.contains(&label), "{}: no {label}…", svg.display());
            }
        }
    }

    #[test]
    fn writes_every_figure_of_a_run_with_observer() {
        let (b, out) = run_file("open_loop.toml", &["duration=0.5"]);
        assert!(out.trace.has_observer());
        let dir = temp_dir("observer");
        let paths = write_plots(&dir, &out.trace, &b.scenario.name).unwrap();
        assert_eq!(paths.len(), 2 * (BASIC.len() + OBSERVER.len()), "{paths:?}");
        check_figures(&dir, &BASIC, &paths);
        check_figures(&dir, &OBSERVER, &paths);
        let svg = std::fs::read_to_string(dir.join("position.svg")).unwrap();
        assert!(svg.contains(&b.scenario.name), "no figure title");
        assert!(svg.contains("d3 position [m]") && svg.contains("q_d (reference)"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn without_observer_only_the_basic_figures() {
        let (b, out) = run_file(
            "closed_loop.toml",
            &["duration=0.3", "metrics.after_s=0", "observer.kind=none"],
        );
        assert!(!out.trace.has_observer());
        let dir = temp_dir("plain");
        let paths = write_outputs(&dir, &b, &out, "closed_loop.toml").unwrap();
        assert_eq!(
            paths[..2],
            [dir.join("trace.csv"), dir.join("summary.json")]
        );
        check_figures(&dir, &BASIC, &paths);
        assert_eq!(paths.len(), 2 + 2 * BASIC.len(), "{paths:?}");
        assert!(!dir.join("estimate_position.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn plot_errors_come_after_the_data() {
        let (b, out) = run_file("open_loop.toml", &["duration=0.05"]);
        let dir = temp_dir("blocked");
        // a directory where the first figure should go: it cannot be written
        std::fs::create_dir_all(dir.join("position.png")).unwrap();
        let err = write_outputs(&dir, &b, &out, "open_loop.toml").unwrap_err();
        assert!(
            matches!(
                &err,
                crate::ScenarioError::Plot(PlotError::Write { path, .. }) if path.ends_with("position.png")
            ),
            "{err}"
        );
        assert!(err.to_string().contains("position.png"), "{err}");
        assert!(!err.is_input());
        assert!(dir.join("trace.csv").is_file() && dir.join("summary.json").is_file());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn generic_panels_constant_empty_and_odd_data() {
        let t: Vec<f64> = (0..50_000).map(|k| f64::from(k) * 1e-4).collect();
        let zero = vec![0.0; t.len()];
        let constant = vec![0.05; t.len()];
        let tiny: Vec<f64> = t.iter().map(|x| 0.05 + 3e-7 * (40.0 * x).sin()).collect();
        let mut nan: Vec<f64> = t.iter().map(|x| 2e4 * x.cos()).collect();
        nan[100] = f64::NAN;
        nan[200] = f64::INFINITY;
        let panels = [
            Panel::new("zero", "z [rad]", vec![Series::solid("zero", &t, &zero)]),
            Panel::new(
                "constant and tiny variation",
                "d [m]",
                vec![
                    Series::solid("0.05", &t, &constant),
                    Series::dashed("tiny", &t, &tiny),
                ],
            ),
            Panel::new(
                "large with NaN",
                "big [N·m]",
                vec![Series::solid("cos", &t, &nan)],
            ),
            Panel::new("empty", "nothing", vec![Series::solid("", &[], &[])]),
        ];
        let dir = temp_dir("generic");
        let paths = write_figure(&dir, "generic", "Generic panels", &panels, 2).unwrap();
        assert_eq!(paths.len(), 2);
        plot_series(&dir.join("stacked.png"), "Stacked", &panels).unwrap();
        assert!(std::fs::read(dir.join("stacked.png")).unwrap().len() > 10_000);
        let svg = std::fs::read_to_string(dir.join("generic.svg")).unwrap();
        assert!(
            svg.contains("d − 0.05 [10⁻⁹ m]"),
            "offset and scale not in the label"
        );
        assert!(svg.contains("big [10³ N·m]"), "scale not in the label");
        let err = plot_series(&dir.join("x.pdf"), "t", &panels).unwrap_err();
        assert!(
            matches!(&err, PlotError::Format { path } if path.ends_with("x.pdf")),
            "{err:?}"
        );
        assert_eq!(
            err.to_string(),
            format!(
                "{}: cannot write: not a .png or .svg file",
                dir.join("x.pdf").display()
            )
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let t: Vec<f64> = (0..100_000).map(f64::from).collect();
        let mut y: Vec<f64> = t.iter().map(|x| (x * 1e-3).sin()).collect();
        y[54_321] = 7.0;
        y[12_345] = -7.0;
        let d = decimate(&t, &y, 4000);
        assert!(d.len() <= 4002);
        assert_eq!((d[0], d[d.len() - 1]), ((0.0, y[0]), (99_999.0, y[99_999])));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(d.contains(&(54_321.0, 7.0)) && d.contains(&(12_345.0, -7.0)));
        assert_eq!(decimate(&t[..10], &y[..10], 4000).len(), 10);
    }

    #[test]
    fn ranges_and_ticks() {
        assert_eq!(padded(Some((0.0, 0.0)), 0.05), (-1.0, 1.0));
        let (lo, hi) = padded(Some((2.0, 2.0)), 0.05);
        assert!((lo - 1.8).abs() < 1e-12 && (hi - 2.2).abs() < 1e-12);
        assert_eq!(padded(None, 0.05), (0.0, 1.0));
        let a = Axis::new(-1.1, 1.1, 6, true);
        assert_eq!(
            a.ticks.iter().map(|v| a.format(*v)).collect::<Vec<_>>(),
            ["−1.0", "−0.5", "0.0", "0.5", "1.0"]
        );
        assert_eq!(a.decorate("q1 position [rad]"), "q1 position [rad]");
        let a = Axis::new(-2.2e-5, 3.1e-5, 6, true);
        assert_eq!(
            a.decorate("q1 deflection [rad]"),
            "q1 deflection [10⁻⁶ rad]"
        );
        assert_eq!(a.format(2e-5), "20");
        let a = Axis::new(0.0, 20.0, 11, false);
        assert_eq!(a.ticks.len(), 11);
        assert_eq!(a.format(4.0), "4");
    }

    /// The 20 s closed-loop run at 1 kHz, plotted; prints the times.
    /// `FLEXJOINT_PLOT_DIR=dir cargo test --release -p flexjoint-scenario
    /// -- --ignored closed_loop_figures --nocapture` keeps the figures.
    #[test]
    #[ignore = "20 s simulation: run in release"]
    fn closed_loop_figures() {
        let (b, out) = run_file("closed_loop.toml", &[]);
        let dir = std::env::var_os("FLEXJOINT_PLOT_DIR")
            .map_or_else(|| temp_dir("closed"), PathBuf::from);
        let start = Instant::now();
        let paths = write_outputs(&dir, &b, &out, "closed_loop.toml").unwrap();
        let all = start.elapsed().as_secs_f64();
        let plots = (0..3)
            .map(|_| {
                let start = Instant::now();
                write_plots(&dir, &out.trace, &b.scenario.name).unwrap();
                start.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min);
        eprintln!(
            "{} samples: write_outputs {all:.3} s, write_plots {plots:.3} s (best of 3) for {} files; run {:.3} s",
            out.trace.len(),
            paths.len() - 2,
            out.wall_time_s
        );
        check_figures(&dir, &BASIC, &paths);
        check_figures(&dir, &OBSERVER, &paths);
    }
}
