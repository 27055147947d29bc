//! Pictures of a flutter result (issue 22 item 3): the V-g and V-f diagrams of one
//! (Mach, density) case, one curve per tracked structural mode with its flutter and
//! divergence points, and the flutter boundary: the lowest flutter speed of each case and its
//! frequency over Mach (or over density when the cases share one Mach), in two panels.
//!
//! They are drawn from the stored result document alone, as a client would draw them, with
//! the conventions of the model plots (curves are polylines of width 2, points circles).

use plotters::prelude::*;

use crate::contract::flutter_result::{
    CrossingKindView, CrossingView, FlutterCaseView, FlutterMethodView, FlutterResult,
};
use crate::contract::Problem;
use crate::plots::chart::{self, Axes, Entry, Series, Style};

/// Where a V-g diagram's damping axis stops: |g| beyond this belongs to a root near the real
/// axis (g = 2 Re p/|Im p| grows without bound as Im p → 0) and would flatten every other
/// curve; such points are left out, and the axis says so.
pub const DAMPING_AXIS_LIMIT: f64 = 2.0;

/// A case and a requested value match when closer than this, relative.
const MATCH: f64 = 1e-9;

#[derive(Debug, Clone, Copy, PartialEq, Eq, utoipa::ToSchema)]
#[schema(rename_all = "kebab-case")]
pub enum FlutterPlotKind {
    VG,
    VF,
    FlutterBoundary,
}

pub const FLUTTER_KINDS: [FlutterPlotKind; 3] = [
    FlutterPlotKind::VG,
    FlutterPlotKind::VF,
    FlutterPlotKind::FlutterBoundary,
];

impl FlutterPlotKind {
    pub fn parse(text: &str) -> Option<FlutterPlotKind> {
        FLUTTER_KINDS.into_iter().find(|k| k.as_str() == text)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            FlutterPlotKind::VG => "v-g",
            FlutterPlotKind::VF => "v-f",
            FlutterPlotKind::FlutterBoundary => "flutter-boundary",
        }
    }
}

/// Which case a V-g or V-f diagram shows (default: the first).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CaseSelection {
    pub mach: Option<f64>,
    pub density: Option<f64>,
}

/// The query of a flutter plot: `mach` and `density` choose the case of a V-g or V-f
/// diagram, and the cases of the boundary (at one density over Mach, or at one Mach over
/// density).
pub fn parse_selection(
    kind: FlutterPlotKind,
    pairs: &[(String, String)],
) -> Result<CaseSelection, Problem> {
    let known: &[&str] = &["mach", "density"];
    let mut selection = CaseSelection::default();
    for (i, (name, value)) in pairs.iter().enumerate() {
        if !known.contains(&name.as_str()) {
            let message = if known.is_empty() {
                format!("the {} plot takes no options", kind.as_str())
            } else {
                format!(
                    "not an option of the {} plot (it takes: {})",
                    kind.as_str(),
                    known.join(", ")
                )
            };
            return Err(Problem::invalid_field(name.clone(), message));
        }
        if pairs[..i].iter().any(|(n, _)| n == name) {
            return Err(Problem::invalid_field(name.clone(), "given more than once"));
        }
        let number = value
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| Problem::invalid_field(name.clone(), "must be a number"))?;
        if name == "mach" {
            selection.mach = Some(number);
        } else {
            selection.density = Some(number);
        }
    }
    Ok(selection)
}

/// The SVG of one flutter plot, or a problem naming the query parameter that prevents it.
pub fn render_flutter(
    kind: FlutterPlotKind,
    result: &FlutterResult,
    selection: &CaseSelection,
) -> Result<String, Problem> {
    match kind {
        FlutterPlotKind::VG => mode_diagram(result, pick(result, selection)?, Quantity::Damping),
        FlutterPlotKind::VF => mode_diagram(result, pick(result, selection)?, Quantity::Frequency),
        FlutterPlotKind::FlutterBoundary => boundary(result, selection),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= MATCH * a.abs().max(b.abs()).max(1.0)
}

/// The first case the selection matches.
fn pick<'a>(
    result: &'a FlutterResult,
    selection: &CaseSelection,
) -> Result<&'a FlutterCaseView, Problem> {
    Ok(selected(result, selection)?[0])
}

/// Every case the selection matches (at least one), in the result's order.
fn selected<'a>(
    result: &'a FlutterResult,
    selection: &CaseSelection,
) -> Result<Vec<&'a FlutterCaseView>, Problem> {
    let cases = result.cases();
    let matching = |c: &&FlutterCaseView| {
        selection
            .mach
            .is_none_or(|m| c.mach.is_some_and(|x| close(x, m)))
            && selection.density.is_none_or(|d| close(c.density, d))
    };
    let chosen: Vec<&FlutterCaseView> = cases.iter().copied().filter(matching).collect();
    if !chosen.is_empty() {
        return Ok(chosen);
    }
    Err(no_such_case(&cases, selection))
}

/// Why no case matches: the parameter, with the values the analysis has.
fn no_such_case(cases: &[&FlutterCaseView], selection: &CaseSelection) -> Problem {
    let listed = |f: &dyn Fn(&FlutterCaseView) -> Option<f64>| {
        let mut v: Vec<String> = cases.iter().filter_map(|c| f(c)).map(chart::tick).collect();
        v.dedup();
        v.join(", ")
    };
    let (field, values) = match selection.mach {
        Some(_) if !cases.iter().any(|c| c.mach.is_some()) => {
            return Problem::invalid_field(
                "mach",
                "the analysis is not over Mach numbers: omit `mach`",
            )
        }
        Some(m) if !cases.iter().any(|c| c.mach.is_some_and(|x| close(x, m))) => {
            ("mach", listed(&|c| c.mach))
        }
        _ => ("density", listed(&|c| Some(c.density))),
    };
    Problem::invalid_field(
        field,
        format!("is not one of the analysis' cases (its values: {values})"),
    )
}

#[derive(Clone, Copy, PartialEq)]
enum Quantity {
    Damping,
    Frequency,
}

fn method_name(result: &FlutterResult) -> &'static str {
    match result.method() {
        FlutterMethodView::StateSpace => "state space",
        FlutterMethodView::Pk => "p-k",
    }
}

fn case_label(case: &FlutterCaseView) -> String {
    let mut t = String::new();
    if let Some(m) = case.mach {
        t.push_str(&format!("Mach {}, ", chart::tick(m)));
    }
    t.push_str(&format!("ρ = {}", chart::tick(case.density)));
    t
}

fn mode_diagram(
    result: &FlutterResult,
    case: &FlutterCaseView,
    quantity: Quantity,
) -> Result<String, Problem> {
    let value = |mode: usize, i: usize| -> f64 {
        let m = &case.modes[mode];
        match quantity {
            Quantity::Damping => m.damping.get(i).copied().flatten().unwrap_or(f64::NAN),
            Quantity::Frequency => m.frequency_hz.get(i).copied().unwrap_or(f64::NAN),
        }
    };
    let mut series: Vec<Series> = (0..case.modes.len())
        .map(|k| {
            let points = case
                .velocities
                .iter()
                .enumerate()
                .map(|(i, v)| (*v, value(k, i)))
                .filter(|(_, y)| quantity == Quantity::Frequency || y.abs() <= DAMPING_AXIS_LIMIT)
                .collect();
            Series::new(points, chart::color(k), Style::Curve)
        })
        .collect();
    let mut entries: Vec<Entry> = case
        .modes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let f0 = m.frequency_hz.first().copied().unwrap_or(f64::NAN);
            Entry::line(
                format!("mode {} ({} Hz)", m.mode + 1, chart::tick(f0)),
                chart::color(k),
            )
        })
        .collect();
    for (kind, label) in [
        (CrossingKindView::Flutter, "flutter"),
        (CrossingKindView::Divergence, "divergence"),
    ] {
        let points: Vec<(f64, f64)> = case
            .crossings
            .iter()
            .filter(|c| c.kind == kind)
            .map(|c| match quantity {
                Quantity::Damping => (c.velocity, 0.0),
                Quantity::Frequency => (c.velocity, c.frequency_hz),
            })
            .collect();
        if !points.is_empty() {
            let color = if kind == CrossingKindView::Flutter {
                RGBColor(0, 0, 0)
            } else {
                RGBColor(120, 120, 120)
            };
            series.push(Series::new(points, color, Style::Dots));
            entries.push(Entry::dot(label, color));
        }
    }
    let (v_lo, v_hi) = chart::padded(case.velocities.iter().copied());
    let y = chart::padded(
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(std::iter::once(0.0)),
    );
    if quantity == Quantity::Damping {
        series.push(Series::new(
            vec![(v_lo, 0.0), (v_hi, 0.0)],
            RGBColor(0, 0, 0),
            Style::Reference,
        ));
    }
    let (what, y_label) = match quantity {
        Quantity::Damping => ("V-g", "damping g = 2·Re p/|Im p| (positive: unstable)"),
        Quantity::Frequency => ("V-f", "frequency Im p/2π (Hz)"),
    };
    let title = format!("{what} ({}) — {}", method_name(result), case_label(case));
    let notes = match case.crossings.is_empty() {
        true => vec![(
            "no flutter or divergence in the velocity range".to_string(),
            (v_lo + 0.05 * (v_hi - v_lo), y.0 + 0.95 * (y.1 - y.0)),
        )],
        false => Vec::new(),
    };
    chart::picture(&title, |area| {
        let axes = Axes {
            x: "velocity V",
            y: y_label,
            notes,
        };
        chart::panel(
            area,
            v_lo..v_hi,
            y.0..y.1,
            ((v_lo, v_hi), y),
            &axes,
            &series,
        )?;
        Ok(entries)
    })
}

/// The lowest flutter (and divergence) speed of each case, over Mach when the cases have
/// several Mach numbers, else over density.
fn boundary(result: &FlutterResult, selection: &CaseSelection) -> Result<String, Problem> {
    let cases = selected(result, selection)?;
    let mut machs: Vec<f64> = cases.iter().filter_map(|c| c.mach).collect();
    machs.dedup_by(|a, b| close(*a, *b));
    let over_mach = machs.len() > 1;
    let x_of = |c: &FlutterCaseView| if over_mach { c.mach } else { Some(c.density) };
    let mut speed = Vec::new();
    let mut frequency = Vec::new();
    let mut entries = Vec::new();
    for (g, group) in density_groups(&cases, over_mach).iter().enumerate() {
        let color = chart::color(g);
        let label = match (over_mach, group.first()) {
            (true, Some(c)) => format!("flutter, ρ = {}", chart::tick(c.density)),
            _ => "flutter".to_string(),
        };
        let flutter: Vec<(f64, &CrossingView)> = group
            .iter()
            .filter_map(|c| Some((x_of(c)?, lowest(c, CrossingKindView::Flutter)?)))
            .collect();
        let at = |f: fn(&CrossingView) -> f64| flutter.iter().map(|(x, c)| (*x, f(c))).collect();
        if let Some(entry) = curve(&mut speed, at(|c| c.velocity), color, &label) {
            entries.push(entry);
        }
        curve(&mut frequency, at(|c| c.frequency_hz), color, &label);
        let divergence: Vec<(f64, f64)> = group
            .iter()
            .filter_map(|c| Some((x_of(c)?, lowest(c, CrossingKindView::Divergence)?.velocity)))
            .collect();
        if !divergence.is_empty() {
            let gray = RGBColor(120, 120, 120);
            speed.push(Series::new(divergence, gray, Style::Dots));
            entries.push(Entry::dot("divergence", gray));
        }
    }
    let xs = chart::padded(cases.iter().filter_map(|c| x_of(c)));
    let v = chart::padded(cases.iter().flat_map(|c| c.velocities.iter().copied()));
    let f = chart::padded(
        frequency
            .iter()
            .flat_map(|s: &Series| s.points.iter().map(|p| p.1))
            .chain(cases.iter().flat_map(mode_frequencies)),
    );
    let notes = match speed.is_empty() {
        true => vec![(
            "no flutter or divergence in the velocity range".to_string(),
            (xs.0 + 0.05 * (xs.1 - xs.0), v.0 + 0.95 * (v.1 - v.0)),
        )],
        false => Vec::new(),
    };
    let x_label = if over_mach {
        "Mach number"
    } else {
        "density ρ"
    };
    let title = format!("Flutter boundary ({})", method_name(result));
    chart::picture(&title, |area| {
        let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 / 2);
        let axes = |y, notes| Axes {
            x: x_label,
            y,
            notes,
        };
        let speed_axes = axes("lowest flutter speed V", notes);
        chart::panel(&top, xs.0..xs.1, v.0..v.1, (xs, v), &speed_axes, &speed)?;
        let frequency_axes = axes("flutter frequency (Hz)", Vec::new());
        chart::panel(
            &bottom,
            xs.0..xs.1,
            f.0..f.1,
            (xs, f),
            &frequency_axes,
            &frequency,
        )?;
        Ok(entries)
    })
}

/// The crossing of `kind` at the lowest velocity of a case.
fn lowest(c: &FlutterCaseView, kind: CrossingKindView) -> Option<&CrossingView> {
    c.crossings
        .iter()
        .filter(|x| x.kind == kind && x.velocity.is_finite())
        .min_by(|a, b| a.velocity.total_cmp(&b.velocity))
}

/// The finite frequencies of a case's modes (the frequency axis' range without a crossing).
fn mode_frequencies(c: &&FlutterCaseView) -> Vec<f64> {
    c.modes
        .iter()
        .flat_map(|m| m.frequency_hz.iter().copied())
        .filter(|f| f.is_finite())
        .collect()
}

/// One curve per density over Mach, or one curve over density.
fn density_groups<'a>(
    cases: &[&'a FlutterCaseView],
    over_mach: bool,
) -> Vec<Vec<&'a FlutterCaseView>> {
    if !over_mach {
        return vec![cases.to_vec()];
    }
    let mut densities: Vec<f64> = Vec::new();
    for c in cases {
        if !densities.iter().any(|d| close(*d, c.density)) {
            densities.push(c.density);
        }
    }
    densities
        .iter()
        .map(|d| {
            cases
                .iter()
                .copied()
                .filter(|c| close(c.density, *d))
                .collect()
        })
        .collect()
}

/// A curve through two or more points, a single point as a dot; the legend entry, if any.
fn curve(
    series: &mut Vec<Series>,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    label: &str,
) -> Option<Entry> {
    match points.len() {
        0 => None,
        1 => {
            series.push(Series::new(points, color, Style::Dots));
            Some(Entry::dot(label, color))
        }
        _ => {
            series.push(Series::new(points.clone(), color, Style::Curve));
            series.push(Series::new(points, color, Style::Dots));
            Some(Entry::line(label, color))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contract::flutter_result::{
        CrossingView, FlutterCases, FlutterModeView, FlutterSingleCase,
    };

    fn case(mach: Option<f64>, density: f64, flutter_at: f64) -> FlutterCaseView {
        let velocities = vec![10.0, 20.0, 30.0];
        FlutterCaseView {
            mach,
            density,
            velocities: velocities.clone(),
            modes: (0..2)
                .map(|k| FlutterModeView {
                    mode: k,
                    frequency_hz: vec![1.0 + k as f64; 3],
                    damping: vec![Some(-0.1), Some(0.0), Some(if k == 0 { 5.0 } else { 0.1 })],
                    damping_ratio: vec![0.05, 0.0, -0.05],
                    reduced_frequency: vec![0.1; 3],
                })
                .collect(),
            crossings: vec![CrossingView {
                kind: CrossingKindView::Flutter,
                mode: 1,
                velocity: flutter_at,
                frequency_hz: 2.0,
                reduced_frequency: 0.1,
                density,
                mach,
                dynamic_pressure: 0.5 * density * flutter_at * flutter_at,
            }],
        }
    }

    /// (curves, circles) of an SVG: polylines of width 2, and circles
    fn count(svg: &str) -> (usize, usize) {
        let doc = roxmltree::Document::parse(svg).unwrap();
        let curves = doc
            .descendants()
            .filter(|n| {
                n.tag_name().name() == "polyline" && n.attribute("stroke-width") == Some("2")
            })
            .count();
        let circles = doc
            .descendants()
            .filter(|n| n.tag_name().name() == "circle")
            .count();
        (curves, circles)
    }

    #[test]
    fn v_g_draws_a_curve_per_mode_and_the_flutter_point() {
        let result = FlutterResult::One(FlutterSingleCase {
            case: case(None, 1.2, 20.0),
            method: FlutterMethodView::Pk,
            warnings: vec![],
        });
        let svg = render_flutter(FlutterPlotKind::VG, &result, &CaseSelection::default()).unwrap();
        // two mode curves; the flutter point and its legend dot
        assert_eq!(count(&svg), (2, 2), "{svg}");
        assert!(svg.contains("V-g (p-k)"));
        let vf = render_flutter(FlutterPlotKind::VF, &result, &CaseSelection::default()).unwrap();
        assert!(vf.contains("frequency Im p/2π (Hz)"));
    }

    #[test]
    fn cases_are_chosen_by_mach_and_density_and_unknown_values_are_named() {
        let result = FlutterResult::Several(FlutterCases {
            cases: vec![case(Some(0.5), 1.2, 20.0), case(Some(0.8), 1.2, 15.0)],
            method: FlutterMethodView::StateSpace,
            warnings: vec![],
        });
        let pairs = vec![("mach".to_string(), "0.8".to_string())];
        let selection = parse_selection(FlutterPlotKind::VG, &pairs).unwrap();
        let svg = render_flutter(FlutterPlotKind::VG, &result, &selection).unwrap();
        assert!(svg.contains("Mach 0.8"));
        let bad = CaseSelection {
            mach: Some(0.6),
            density: None,
        };
        let p = render_flutter(FlutterPlotKind::VF, &result, &bad).unwrap_err();
        assert_eq!(p.errors[0].field, "mach");
        assert!(p.errors[0].message.contains("0.5, 0.8"), "{:?}", p.errors);
        let unknown = vec![("case".to_string(), "1".to_string())];
        let none = parse_selection(FlutterPlotKind::FlutterBoundary, &unknown).unwrap_err();
        assert_eq!(none.errors[0].field, "case");
        // the boundary: a speed and a frequency curve over Mach through both flutter points
        let all = CaseSelection::default();
        let svg = render_flutter(FlutterPlotKind::FlutterBoundary, &result, &all).unwrap();
        assert_eq!(count(&svg).0, 2);
        assert!(svg.contains("Mach number"));
        assert!(svg.contains("flutter frequency (Hz)"));
        // at one Mach number: one case, over density, a point in each panel (and the
        // legend's) and no curve
        let one = render_flutter(FlutterPlotKind::FlutterBoundary, &result, &selection).unwrap();
        assert_eq!(count(&one), (0, 3));
        assert!(one.contains("density"));
        let p = render_flutter(FlutterPlotKind::FlutterBoundary, &result, &bad).unwrap_err();
        assert_eq!(p.errors[0].field, "mach");
    }
}
