//! The study's figures, as SVG and PNG, drawn with plotters from result rows (and, for the
//! propagation figures, from the norms and the tip paths they produce).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use crate::error::SimError;
use crate::results::ResultRow;

/// DejaVu Sans 2.37 (`fonts/DejaVuSans.ttf`, its licence in `fonts/LICENSE-DejaVu`): every
/// figure's text is set in it. plotters draws text through ab_glyph from the fonts registered
/// with it, never from the system's, so the figures look the same on every machine.
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The font family every text style here names.
const FAMILY: &str = "sans-serif";

/// Registers [`FONT`] as [`FAMILY`] with plotters, once per process.
fn register_font() -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err("the bundled font fonts/DejaVuSans.ttf is not a font ab_glyph can read".into())
    }
}

/// A dashed line's dash and gap, pixels.
const DASH: (i32, i32) = (8, 4);

/// How a line is drawn: its colour, its width and whether it is dashed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Look {
    colour: RGBColor,
    width: u32,
    dashed: bool,
}

impl Look {
    const fn solid(colour: RGBColor) -> Self {
        Look {
            colour,
            width: 2,
            dashed: false,
        }
    }

    const fn dashed(colour: RGBColor) -> Self {
        Look {
            colour,
            width: 2,
            dashed: true,
        }
    }

    /// A 24-pixel sample of the line, for legends, starting at `(x, y)` (solid: one dash the
    /// sample's length).
    fn sample(self, (x, y): (i32, i32)) -> DashedPathElement<std::vec::IntoIter<(i32, i32)>, i32> {
        let (dash, gap) = if self.dashed { DASH } else { (24, 1) };
        DashedPathElement::new(
            vec![(x, y), (x + 24, y)],
            dash,
            gap,
            self.colour.stroke_width(self.width),
        )
    }
}

/// Every norm in one colour and style in every figure (main, study, propagation, example):
/// the finite differences solid, the kernels dashed. The first six colours are Okabe and Ito's,
/// which stay apart for the common colour-vision deficiencies (and, dashed or not, the kernels
/// never share a colour with a finite difference); the last two a purple and a brown.
const NORM_LOOKS: [(&str, Look); 9] = [
    ("euclidean", Look::solid(RGBColor(0, 114, 178))),
    ("velocity", Look::solid(RGBColor(230, 159, 0))),
    ("acceleration", Look::solid(RGBColor(0, 158, 115))),
    ("jerk", Look::solid(RGBColor(204, 121, 167))),
    ("rbf:1", Look::dashed(RGBColor(213, 94, 0))),
    ("rbf:2", Look::dashed(RGBColor(86, 180, 233))),
    ("rbf:3", Look::dashed(RGBColor(120, 80, 160))),
    ("rbf:5", Look::dashed(RGBColor(140, 100, 60))),
    // The interpretation that learns the norm: black and thicker, drawn over the fixed ones.
    (
        "adaptive",
        Look {
            colour: RGBColor(0, 0, 0),
            width: 3,
            dashed: false,
        },
    ),
];

/// Every learner in one colour in the learners figure.
const LEARNER_LOOKS: [(&str, Look); 7] = [
    ("gradient", Look::solid(RGBColor(0, 114, 178))),
    ("kalman", Look::solid(RGBColor(230, 159, 0))),
    ("one-feature", Look::solid(RGBColor(0, 158, 115))),
    ("confidence", Look::solid(RGBColor(213, 94, 0))),
    ("passive-aggressive", Look::solid(RGBColor(120, 80, 160))),
    ("passive-aggressive-i", Look::solid(RGBColor(86, 180, 233))),
    (
        "passive-aggressive-ii",
        Look::solid(RGBColor(204, 121, 167)),
    ),
];

/// For a label in neither table (another kernel width, a new learner): dashed, in one of these,
/// chosen by the label itself, so that it too is drawn alike in every figure.
const OTHER_COLOURS: [RGBColor; 5] = [
    RGBColor(110, 110, 110),
    RGBColor(128, 128, 0),
    RGBColor(0, 128, 128),
    RGBColor(128, 0, 64),
    RGBColor(40, 40, 140),
];

/// The planned path of the example figure: under no norm's colour, dashed and thicker, drawn
/// after the others so that it is never hidden.
const PLANNED: Look = Look {
    colour: RGBColor(40, 40, 40),
    width: 3,
    dashed: true,
};

fn look_in(table: &[(&str, Look)], label: &str) -> Look {
    table
        .iter()
        .find(|(name, _)| *name == label)
        .map_or_else(|| other_look(label), |(_, look)| *look)
}

/// The fallback: a colour from [`OTHER_COLOURS`] by an FNV-1a hash of the label.
fn other_look(label: &str) -> Look {
    let hash = label.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    });
    Look {
        colour: OTHER_COLOURS[(hash % OTHER_COLOURS.len() as u64) as usize],
        width: 2,
        dashed: true,
    }
}

fn norm_look(label: &str) -> Look {
    look_in(&NORM_LOOKS, label)
}

fn learner_look(label: &str) -> Look {
    look_in(&LEARNER_LOOKS, label)
}

/// Draws `points` as one line in `look`, with a legend entry `label`.
fn draw_line<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    points: Vec<CT::From>,
    look: Look,
    label: &str,
) -> Drawn<DB>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
    CT::From: Clone + 'static,
{
    let style = look.colour.stroke_width(look.width);
    let series = if look.dashed {
        chart.draw_series(DashedLineSeries::new(points, DASH.0, DASH.1, style))?
    } else {
        chart.draw_series(LineSeries::new(points, style))?
    };
    series.label(label).legend(move |at| look.sample(at));
    Ok(())
}

type Drawn<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Draws with `draw` into `stem.svg` and `stem.png`; returns both paths.
fn both_formats(
    stem: &Path,
    size: (u32, u32),
    draw_svg: impl Fn(DrawingArea<SVGBackend<'_>, Shift>) -> Drawn<SVGBackend<'_>>,
    draw_png: impl Fn(DrawingArea<BitMapBackend<'_>, Shift>) -> Drawn<BitMapBackend<'_>>,
) -> Result<Vec<PathBuf>, SimError> {
    let fail = |path: &Path, e: String| SimError::Figure {
        figure: path.display().to_string(),
        message: e,
    };
    register_font().map_err(|e| fail(stem, e))?;
    let svg = stem.with_extension("svg");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw_svg(root).map_err(|e| fail(&svg, e.to_string()))?;
    }
    let png = stem.with_extension("png");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        draw_png(root).map_err(|e| fail(&png, e.to_string()))?;
    }
    Ok(vec![svg, png])
}

/// Median and quartiles of a sample (NaN-free).
fn quartiles(values: &mut [f64]) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let at = |p: f64| {
        let x = p * (values.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        values[lo] + (values[hi] - values[lo]) * (x - lo as f64)
    };
    (at(0.25), at(0.5), at(0.75))
}

/// Per-iteration statistics of one line: (iteration, low, middle, high).
type Line = Vec<(f64, f64, f64, f64)>;

/// How the runs at one iteration are summarised into a line's middle and band.
#[derive(Clone, Copy)]
enum Summary {
    /// Median, band the interquartile range (the paper's main figure).
    Median,
    /// Mean, band one standard error (the paper's study figure).
    MeanSe,
}

/// One line per name in `names`: the runs whose `key` is that name, summarised per iteration.
fn lines_by(
    rows: &[&ResultRow],
    names: &[String],
    key: impl Fn(&ResultRow) -> &str,
    summary: Summary,
) -> Vec<(String, Line)> {
    names
        .iter()
        .filter_map(|name| {
            let mut by_iteration: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
            for r in rows.iter().filter(|r| key(r) == name) {
                by_iteration
                    .entry(r.iteration)
                    .or_default()
                    .push(r.normalized_cost);
            }
            (!by_iteration.is_empty()).then(|| {
                let line = by_iteration
                    .into_iter()
                    .map(|(i, mut v)| match summary {
                        Summary::Median => {
                            let (q1, q2, q3) = quartiles(&mut v);
                            (i as f64, q1, q2, q3)
                        }
                        Summary::MeanSe => {
                            let n = v.len() as f64;
                            let mean = v.iter().sum::<f64>() / n;
                            let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                                / (n - 1.0).max(1.0);
                            let se = (var / n).sqrt();
                            (i as f64, mean - se, mean, mean + se)
                        }
                    })
                    .collect();
                (name.clone(), line)
            })
        })
        .collect()
}

fn median_lines(rows: &[&ResultRow], norms: &[String]) -> Vec<(String, Line)> {
    lines_by(rows, norms, |r| &r.norm, Summary::Median)
}

fn mean_se_lines(rows: &[&ResultRow], norms: &[String]) -> Vec<(String, Line)> {
    lines_by(rows, norms, |r| &r.norm, Summary::MeanSe)
}

/// The rows of the paper's design: the first learner in the results (the paper's gradient
/// update unless a config leaves it out) and no hidden object types.
fn paper_rows<'a>(rows: &'a [ResultRow], experiment: &str) -> Vec<&'a ResultRow> {
    let first = rows
        .iter()
        .find(|r| r.experiment == experiment)
        .map(|r| r.learner.as_str());
    rows.iter()
        .filter(|r| {
            r.experiment == experiment && r.hidden == 0 && Some(r.learner.as_str()) == first
        })
        .collect()
}

fn distinct<'a>(rows: &[&'a ResultRow], key: impl Fn(&'a ResultRow) -> &'a str) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    for r in rows {
        let k = key(r);
        if !seen.iter().any(|s| s == k) {
            seen.push(k.to_string());
        }
    }
    seen
}

/// A (types, instances) cell and its lines.
type Cell = (usize, usize, Vec<(String, Line)>);

/// Cuts a piecewise-linear curve to `lo <= y <= hi`: where it leaves the range it runs along
/// the edge, with the crossing points inserted, so the cut curve is exact.
fn clip_curve(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len());
    for (k, &(x, y)) in points.iter().enumerate() {
        if k > 0 {
            let (x0, y0) = points[k - 1];
            let mut crossings: Vec<f64> = [lo, hi]
                .into_iter()
                .filter(|edge| (y0 - edge) * (y - edge) < 0.0)
                .map(|edge| (edge - y0) / (y - y0))
                .collect();
            crossings.sort_by(f64::total_cmp);
            out.extend(crossings.into_iter().map(|t| {
                let (cx, cy) = (x0 + t * (x - x0), y0 + t * (y - y0));
                (cx, cy.clamp(lo, hi))
            }));
        }
        out.push((x, y.clamp(lo, hi)));
    }
    out
}

/// A line's band as a polygon inside `lo..hi` (its upper edge, then its lower edge back).
fn band_polygon(line: &Line, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let upper: Vec<(f64, f64)> = line.iter().map(|p| (p.0, p.3)).collect();
    let lower: Vec<(f64, f64)> = line.iter().rev().map(|p| (p.0, p.1)).collect();
    let mut band = clip_curve(&upper, lo, hi);
    band.extend(clip_curve(&lower, lo, hi));
    band
}

/// Whether any band leaves `range` (the figure's caption then says it was cut).
fn bands_clipped(lines: &[(String, Line)], range: (f64, f64)) -> bool {
    lines
        .iter()
        .flat_map(|(_, l)| l.iter())
        .any(|p| p.1 < range.0 || p.3 > range.1)
}

/// Tick labels for a count on an `f64` axis: the whole numbers, nothing between them.
fn whole(x: &f64) -> String {
    if x.fract() == 0.0 {
        format!("{x:.0}")
    } else {
        String::new()
    }
}

/// One panel: a title, lines with shaded bands clipped to the axes.
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    lines: &[(String, Line)],
    look: fn(&str) -> Look,
    y_range: (f64, f64),
    y_label: &str,
) -> Drawn<DB> {
    let x_max = lines
        .iter()
        .flat_map(|(_, l)| l.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FAMILY, 15))
        .margin(6)
        .x_label_area_size(28)
        .y_label_area_size(44)
        .build_cartesian_2d(0.0..x_max, y_range.0..y_range.1)?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .y_desc(y_label)
        .x_labels(x_max as usize + 1)
        .x_label_formatter(&whole)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (name, line) in lines {
        let colour = look(name).colour;
        chart.draw_series(std::iter::once(Polygon::new(
            band_polygon(line, y_range.0, y_range.1),
            colour.mix(0.15),
        )))?;
    }
    // The lines after every band, so that no band veils a line.
    for (name, line) in lines {
        draw_line(
            &mut chart,
            line.iter().map(|p| (p.0, p.2)).collect(),
            look(name),
            name,
        )?;
    }
    Ok(())
}

fn norms_in(rows: &[&ResultRow]) -> Vec<String> {
    distinct(rows, |r| &r.norm)
}

/// Middle lines are drawn whole up to this normalised cost (three times the straight line's
/// excess): a norm that diverges past it (passive-aggressive under Euclidean reaches a median
/// of 72) would otherwise squash every other line to the bottom. The heading says when a line
/// was clipped.
const LINE_CAP: f64 = 3.0;

/// The y range: every middle line up to [`LINE_CAP`], and the bands up to 1.25 (a band above
/// that says only "some runs got worse", and would squash the lines); what is outside is
/// clipped.
fn y_range(lines: &[(String, Line)]) -> (f64, f64) {
    let (lo, hi) =
        lines
            .iter()
            .flat_map(|(_, l)| l.iter())
            .fold((0.0f64, 1.0f64), |(lo, hi), p| {
                (
                    lo.min(p.1.max(-0.25)).min(p.2.max(-LINE_CAP)),
                    hi.max(p.3.min(1.25)).max(p.2.min(LINE_CAP)),
                )
            });
    (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
}

/// Whether a middle line leaves `range` (it diverged past [`LINE_CAP`]).
fn lines_clipped(lines: &[(String, Line)], range: (f64, f64)) -> bool {
    lines
        .iter()
        .flat_map(|(_, l)| l.iter())
        .any(|p| p.2 < range.0 || p.2 > range.1)
}

/// A row of line samples and names, centred: the one legend of a figure, above its panels, so
/// that it covers none of them.
fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(String, Look)],
) -> Drawn<DB> {
    let font: TextStyle = (FAMILY, 13).into_text_style(area);
    let (width, _) = area.dim_in_pixel();
    let widths = entries
        .iter()
        .map(|(name, _)| Ok(30 + area.estimate_text_size(name, &font)?.0 as i32 + 20))
        .collect::<Result<Vec<i32>, _>>()?;
    let mut x = (width as i32 - widths.iter().sum::<i32>()).max(0) / 2;
    for ((name, look), w) in entries.iter().zip(widths) {
        area.draw(&look.sample((x, 10)))?;
        area.draw(&Text::new(name.clone(), (x + 30, 3), font.clone()))?;
        x += w;
    }
    Ok(())
}

/// Splits a figure into its title, its legend strip and the rest, drawing the first two.
fn frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    entries: &[(String, Look)],
) -> Result<DrawingArea<DB, Shift>, DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(56);
    let (title_area, strip) = top.split_vertically(32);
    // The heading's size, shrunk until it fits the figure's width (a long caption of what
    // was clipped would otherwise run off both edges).
    let (width, _) = title_area.dim_in_pixel();
    let mut size = 17;
    while size > 10 {
        let font: TextStyle = (FAMILY, size).into_text_style(&title_area);
        if title_area.estimate_text_size(title, &font)?.0 + 16 <= width {
            break;
        }
        size -= 1;
    }
    title_area.titled(title, (FAMILY, size))?;
    legend_strip(&strip, entries)?;
    Ok(body)
}

fn entries(names: &[String], look: fn(&str) -> Look) -> Vec<(String, Look)> {
    names.iter().map(|n| (n.clone(), look(n))).collect()
}

/// The band's description in a caption, saying whether it was clipped.
fn band_note(what: &str, clipped: bool) -> String {
    if clipped {
        format!("band: {what}, clipped to the axes")
    } else {
        format!("band: {what}")
    }
}

/// The paper's main figure: median normalised cost per iteration, one line per norm with its
/// interquartile band, one panel per (types, instances) cell.
pub fn main_figure(rows: &[ResultRow], dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let sim = paper_rows(rows, "sim");
    if sim.is_empty() {
        return Ok(Vec::new());
    }
    let norms = norms_in(&sim);
    let legend = entries(&norms, norm_look);
    let mut types: Vec<usize> = sim.iter().map(|r| r.types).collect();
    types.sort_unstable();
    types.dedup();
    let mut instances: Vec<usize> = sim.iter().map(|r| r.instances).collect();
    instances.sort_unstable();
    instances.dedup();
    let cells: Vec<Cell> = types
        .iter()
        .flat_map(|&k| instances.iter().map(move |&m| (k, m)))
        .map(|(k, m)| {
            let cell: Vec<&ResultRow> = sim
                .iter()
                .copied()
                .filter(|r| r.types == k && r.instances == m)
                .collect();
            (k, m, median_lines(&cell, &norms))
        })
        .collect();
    let panels: Vec<(String, Vec<(String, Line)>)> = cells
        .into_iter()
        .map(|(k, m, lines)| {
            let title = format!(
                "{k} type{}, {m} instance{} each",
                if k == 1 { "" } else { "s" },
                if m == 1 { "" } else { "s" }
            );
            (title, lines)
        })
        .collect();
    grid_figure(
        &dir.join("main"),
        "median normalised cost per iteration",
        "interquartile range",
        &panels,
        (types.len(), instances.len(), 360),
        &legend,
        norm_look,
    )
}

/// Panels of (title, lines) in an nr x nc grid (columns `column_width` pixels wide) under one heading (which says what the bands
/// are, and whether they were clipped) and one legend strip, on one y range, into `stem`.svg and
/// .png.
fn grid_figure(
    stem: &Path,
    heading: &str,
    band: &str,
    panels: &[(String, Vec<(String, Line)>)],
    (nr, nc, column_width): (usize, usize, u32),
    legend: &[(String, Look)],
    look: fn(&str) -> Look,
) -> Result<Vec<PathBuf>, SimError> {
    let all: Vec<(String, Line)> = panels.iter().flat_map(|p| p.1.clone()).collect();
    let range = y_range(&all);
    let lines_note = if lines_clipped(&all, range) {
        format!("; lines beyond {LINE_CAP} clipped")
    } else {
        String::new()
    };
    let title = format!(
        "{heading} ({}{lines_note})",
        band_note(band, bands_clipped(&all, range))
    );
    // Wide enough for the one-row legend too (about 7.5 pixels per character at its 13 px,
    // plus each entry's sample line and gap): seven learners do not fit two 380-pixel columns.
    let legend_width: u32 = legend
        .iter()
        .map(|(name, _)| 50 + (7.5 * name.chars().count() as f64).ceil() as u32)
        .sum::<u32>()
        + 40;
    let size = (
        (column_width * nc as u32).max(720).max(legend_width),
        280 * nr as u32 + 56,
    );
    macro_rules! draw {
        () => {
            |root| {
                let body = frame(&root, &title, legend)?;
                for (area, (title, lines)) in body.split_evenly((nr, nc)).iter().zip(panels) {
                    panel(area, title, lines, look, range, "normalised cost")?;
                }
                root.present()
            }
        };
    }
    both_formats(stem, size, draw!(), draw!())
}

/// The user-study analogue: mean normalised cost (band: standard error) per iteration in each
/// study scene, for each location model, one line per norm.
pub fn study_figure(rows: &[ResultRow], dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let study = paper_rows(rows, "study");
    if study.is_empty() {
        return Ok(Vec::new());
    }
    let norms = norms_in(&study);
    let legend = entries(&norms, norm_look);
    let mut scenes: Vec<String> = study.iter().map(|r| r.scene.clone()).collect();
    scenes.sort();
    scenes.dedup();
    let mut users: Vec<String> = study.iter().map(|r| r.user.clone()).collect();
    users.sort();
    users.dedup();
    let panels: Vec<(String, Vec<(String, Line)>)> = scenes
        .iter()
        .flat_map(|s| users.iter().map(move |u| (s, u)))
        .map(|(s, u)| {
            let cell: Vec<&ResultRow> = study
                .iter()
                .copied()
                .filter(|r| &r.scene == s && &r.user == u)
                .collect();
            (format!("{s}, user: {u}"), mean_se_lines(&cell, &norms))
        })
        .collect();
    grid_figure(
        &dir.join("study"),
        "study scenes: mean normalised cost per correction",
        "standard error",
        &panels,
        (scenes.len(), users.len(), 380),
        &legend,
        norm_look,
    )
}

/// The most panels side by side in a figure that must stay readable at page width.
const MAX_COLUMNS: usize = 4;

/// The learners compared: median normalised cost per iteration over every random environment
/// of every cell, one line per learner, one panel per (hidden object types, norm). Drawn only
/// when the results hold more than one learner or a misspecified case. The panels wrap into a
/// grid at most [`MAX_COLUMNS`] wide: one case (every feature known) fills rows of norms; more
/// cases put one case per row while the norms fit in a row, else one norm per row with the
/// cases side by side.
pub fn learners_figure(rows: &[ResultRow], dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let sim: Vec<&ResultRow> = rows.iter().filter(|r| r.experiment == "sim").collect();
    let learners = distinct(&sim, |r| &r.learner);
    let mut hidden: Vec<usize> = sim.iter().map(|r| r.hidden).collect();
    hidden.sort_unstable();
    hidden.dedup();
    if sim.is_empty() || (learners.len() < 2 && hidden.len() < 2) {
        return Ok(Vec::new());
    }
    let norms = norms_in(&sim);
    let legend = entries(&learners, learner_look);
    let by_norm = hidden.len() > 1 && norms.len() > MAX_COLUMNS;
    let order: Vec<(usize, &String)> = if by_norm {
        norms
            .iter()
            .flat_map(|n| hidden.iter().map(move |&h| (h, n)))
            .collect()
    } else {
        hidden
            .iter()
            .flat_map(|&h| norms.iter().map(move |n| (h, n)))
            .collect()
    };
    let (rows, columns) = if hidden.len() == 1 {
        let columns = norms.len().min(MAX_COLUMNS);
        (norms.len().div_ceil(columns), columns)
    } else if by_norm {
        (norms.len(), hidden.len())
    } else {
        (hidden.len(), norms.len())
    };
    let panels: Vec<(String, Vec<(String, Line)>)> = order
        .into_iter()
        .map(|(h, n)| {
            let cell: Vec<&ResultRow> = sim
                .iter()
                .copied()
                .filter(|r| r.hidden == h && &r.norm == n)
                .collect();
            let title = match h {
                0 => format!("{n}: every feature known"),
                _ => format!(
                    "{n}: {h} hidden object type{}",
                    if h == 1 { "" } else { "s" }
                ),
            };
            (
                title,
                lines_by(&cell, &learners, |r| &r.learner, Summary::Median),
            )
        })
        .collect();
    grid_figure(
        &dir.join("learners"),
        "learners: median normalised cost per iteration over all cells",
        "interquartile range",
        &panels,
        (rows, columns, 380),
        &legend,
        learner_look,
    )
}

/// How each norm spreads a unit correction: one curve per norm (the paper's Fig. 2).
pub fn propagation_figure(
    curves: &[(String, Vec<f64>)],
    at: usize,
    dir: &Path,
) -> Result<Vec<PathBuf>, SimError> {
    let names: Vec<String> = curves.iter().map(|c| c.0.clone()).collect();
    let legend = entries(&names, norm_look);
    let n = curves.first().map_or(2, |c| c.1.len()).max(2);
    let lo = curves
        .iter()
        .flat_map(|c| c.1.iter())
        .fold(0.0f64, |a, b| a.min(*b));
    let hi = curves
        .iter()
        .flat_map(|c| c.1.iter())
        .fold(1.0f64, |a, b| a.max(*b));
    let title = format!("how each norm propagates a unit correction at waypoint {at}");
    macro_rules! draw {
        () => {
            |root| {
                let body = frame(&root, &title, &legend)?;
                // Waypoints are counted: an integer axis, whole-number ticks.
                let mut chart = ChartBuilder::on(&body)
                    .margin(10)
                    .x_label_area_size(32)
                    .y_label_area_size(48)
                    .build_cartesian_2d(0..(n - 1) as i32, (lo - 0.05)..(hi + 0.05))?;
                chart
                    .configure_mesh()
                    .x_desc("waypoint")
                    .y_desc("change per unit correction")
                    .x_labels(n.min(21))
                    .light_line_style(WHITE.mix(0.0))
                    .draw()?;
                for (name, curve) in curves {
                    let look = norm_look(name);
                    let points: Vec<(i32, f64)> = curve
                        .iter()
                        .enumerate()
                        .map(|(t, v)| (t as i32, *v))
                        .collect();
                    chart.draw_series(
                        points
                            .iter()
                            .map(|&p| Circle::new(p, 2, look.colour.filled())),
                    )?;
                    draw_line(&mut chart, points, look, name)?;
                }
                root.present()
            }
        };
    }
    both_formats(&dir.join("propagation"), (720, 440), draw!(), draw!())
}

/// Tip paths in a scene, seen from above and from the side.
#[derive(Debug, Clone)]
pub struct TipPaths {
    /// Axis-aligned boxes to draw: (label, centre, half-extents).
    pub boxes: Vec<(String, [f64; 3], [f64; 3])>,
    /// (label, tip positions along the trajectory).
    pub paths: Vec<(String, Vec<[f64; 3]>)>,
    /// The corrected tip position.
    pub corrected: [f64; 3],
}

/// One correction extrapolated by each norm, drawn as the tip's path (the paper's Fig. 3). A
/// path labelled `planned` is the trajectory before the correction: drawn dashed, thicker and
/// last, so that it shows through the paths that coincide with it.
pub fn example_figure(data: &TipPaths, dir: &Path) -> Result<Vec<PathBuf>, SimError> {
    let look = |name: &str| {
        if name == "planned" {
            PLANNED
        } else {
            norm_look(name)
        }
    };
    // The planned path last, the norms in their order.
    let mut paths: Vec<&(String, Vec<[f64; 3]>)> = data.paths.iter().collect();
    paths.sort_by_key(|p| p.0 == "planned");
    let legend: Vec<(String, Look)> = data
        .paths
        .iter()
        .map(|p| (p.0.clone(), look(&p.0)))
        .collect();
    let points = data
        .paths
        .iter()
        .flat_map(|p| p.1.iter())
        .chain(std::iter::once(&data.corrected));
    let corners = data.boxes.iter().flat_map(|(_, c, h)| {
        [
            [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
            [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
        ]
    });
    let all: Vec<[f64; 3]> = points.copied().chain(corners).collect();
    let bound = |k: usize| {
        let (lo, hi) = all.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        });
        let pad = 0.05 * (hi - lo).max(0.1);
        (lo - pad, hi + pad)
    };
    let views = [("top view (x, y)", 0, 1), ("side view (x, z)", 0, 2)];
    macro_rules! draw {
        () => {
            |root| {
                let body = frame(
                    &root,
                    "one correction (black dot) extrapolated by each norm: the tip's path",
                    &legend,
                )?;
                for (area, (title, a, b)) in body.split_evenly((1, 2)).iter().zip(views) {
                    let (x0, x1) = bound(a);
                    let (y0, y1) = bound(b);
                    let mut chart = ChartBuilder::on(area)
                        .caption(title, (FAMILY, 14))
                        .margin(8)
                        .x_label_area_size(28)
                        .y_label_area_size(44)
                        .build_cartesian_2d(x0..x1, y0..y1)?;
                    chart
                        .configure_mesh()
                        .x_desc("m")
                        .y_desc("m")
                        .light_line_style(WHITE.mix(0.0))
                        .draw()?;
                    for (label, c, h) in &data.boxes {
                        let shade = if label == "table" {
                            RGBColor(200, 180, 150)
                        } else {
                            RGBColor(170, 170, 200)
                        };
                        chart.draw_series(std::iter::once(Rectangle::new(
                            [(c[a] - h[a], c[b] - h[b]), (c[a] + h[a], c[b] + h[b])],
                            shade.mix(0.5).filled(),
                        )))?;
                    }
                    for (name, path) in &paths {
                        draw_line(
                            &mut chart,
                            path.iter().map(|p| (p[a], p[b])).collect(),
                            look(name),
                            name,
                        )?;
                    }
                    chart.draw_series(std::iter::once(Circle::new(
                        (data.corrected[a], data.corrected[b]),
                        5,
                        BLACK.filled(),
                    )))?;
                }
                root.present()
            }
        };
    }
    both_formats(&dir.join("example"), (1000, 466), draw!(), draw!())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clipped_curve_stays_in_range_and_keeps_its_crossings() {
        // Up through the top edge at x = 0.5, back down through it at x = 1.5, then down
        // through the bottom edge at x = 2.5.
        let curve = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, -2.0)];
        let clipped = clip_curve(&curve, -1.0, 1.0);
        assert!(clipped.iter().all(|p| (-1.0..=1.0).contains(&p.1)));
        let expected = [
            (0.0, 0.0),
            (0.5, 1.0),
            (1.0, 1.0),
            (1.5, 1.0),
            (2.0, 0.0),
            (2.5, -1.0),
            (3.0, -1.0),
        ];
        close(&clipped, &expected);
        // A segment through both edges gets both crossings, in order along it.
        close(
            &clip_curve(&[(0.0, -3.0), (6.0, 3.0)], -1.0, 1.0),
            &[(0.0, -1.0), (2.0, -1.0), (4.0, 1.0), (6.0, 1.0)],
        );
    }

    fn close(got: &[(f64, f64)], want: &[(f64, f64)]) {
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g.0 - w.0).abs() < 1e-12 && (g.1 - w.1).abs() < 1e-12,
                "{got:?}"
            );
        }
    }

    #[test]
    fn a_band_inside_the_range_is_left_alone() {
        let line: Line = vec![(0.0, 0.1, 0.2, 0.3), (1.0, 0.2, 0.3, 0.4)];
        assert_eq!(
            band_polygon(&line, 0.0, 1.0),
            vec![(0.0, 0.3), (1.0, 0.4), (1.0, 0.2), (0.0, 0.1)]
        );
        let lines = vec![("euclidean".to_string(), line)];
        assert!(!bands_clipped(&lines, (0.0, 1.0)));
        assert!(bands_clipped(&lines, (0.15, 1.0)));
    }

    /// A diverging line (a median of 72) does not set the range: the others keep the axes,
    /// and the line is reported clipped.
    #[test]
    fn a_diverging_line_is_clipped_not_followed() {
        let calm: Line = vec![(0.0, 0.0, 1.0, 1.0), (1.0, 0.1, 0.2, 0.4)];
        let wild: Line = vec![(0.0, 0.0, 1.0, 1.0), (1.0, 50.0, 72.0, 90.0)];
        let lines = vec![("rbf:3".to_string(), calm), ("euclidean".to_string(), wild)];
        let range = y_range(&lines);
        let (lo, hi) = (0.0 - 0.05 * LINE_CAP, LINE_CAP + 0.05 * LINE_CAP);
        assert!(
            (range.0 - lo).abs() < 1e-12 && (range.1 - hi).abs() < 1e-12,
            "{range:?}"
        );
        assert!(lines_clipped(&lines, range));
        assert!(!lines_clipped(&lines[..1], y_range(&lines[..1])));
    }

    #[test]
    fn every_norm_and_learner_has_its_own_look_and_others_a_stable_one() {
        for table in [&NORM_LOOKS[..], &LEARNER_LOOKS[..]] {
            for (k, (a, look)) in table.iter().enumerate() {
                for (b, other) in &table[k + 1..] {
                    assert_ne!(look.colour, other.colour, "{a} and {b}");
                }
            }
        }
        assert_eq!(norm_look("velocity"), NORM_LOOKS[1].1);
        assert_eq!(learner_look("kalman"), LEARNER_LOOKS[1].1);
        // Not in the table: the same look every time it is asked for, dashed.
        assert_eq!(norm_look("rbf:4"), norm_look("rbf:4"));
        assert!(norm_look("rbf:4").dashed);
        assert!(OTHER_COLOURS.contains(&learner_look("someone-new").colour));
    }

    #[test]
    fn the_propagation_and_example_figures_are_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let curves: Vec<(String, Vec<f64>)> = ["euclidean", "velocity", "rbf:2", "rbf:7"]
            .iter()
            .map(|n| {
                let curve = (0..11)
                    .map(|t| 1.0 - (t as f64 - 5.0).abs() / 5.0)
                    .collect();
                (n.to_string(), curve)
            })
            .collect();
        let mut written = propagation_figure(&curves, 5, dir.path()).unwrap();
        let path = |dz: f64| (0..9).map(|t| [t as f64 * 0.1, 0.0, 0.5 + dz]).collect();
        let data = TipPaths {
            boxes: vec![("table".into(), [0.4, 0.0, -0.05], [0.6, 0.6, 0.05])],
            paths: vec![
                ("planned".into(), path(0.0)),
                ("euclidean".into(), path(-0.05)),
                ("velocity".into(), path(-0.1)),
            ],
            corrected: [0.4, 0.0, 0.35],
        };
        written.extend(example_figure(&data, dir.path()).unwrap());
        assert_eq!(written.len(), 4);
        for file in written {
            let bytes = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
            assert!(bytes > 1000, "{}: {bytes} bytes", file.display());
        }
    }
}
