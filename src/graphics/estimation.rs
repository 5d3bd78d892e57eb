//! `estimation.png`, the paper's Fig. 2: the MHE's T_sc estimate against the noisy
//! measurement and the truth at the end of identification, and the 4-hour open-loop
//! prediction residuals (mean ± one standard deviation) against the horizon, and beside
//! the trace the 4-hour prediction RMSE by hour of day (every start scored).

use std::path::Path;

use plotters::prelude::*;

use super::plot::{self, TimeAxis, CAPTION_PX, FONT, LABEL_PX};
use super::{CsvTable, FigureError};
use crate::identification::{IdentificationReport, OutputResiduals};

/// Hours of the trace shown (the end of the identification phase).
const TRACE_HOURS: f64 = 24.0;

/// Draws the estimation figure from `identification.csv` and the identification report;
/// returns the SVG text.
pub fn estimation_svg(
    trace: &CsvTable,
    report: &IdentificationReport,
    dt_s: f64,
) -> Result<String, FigureError> {
    let t_s = trace.column("t_s")?;
    let meas = trace.column("t_sc_meas_c")?;
    let truth = trace.column("t_sc_true_c")?;
    let est = trace.column("t_sc_est_c")?;
    let k = trace.column("k")?;
    let t_end = t_s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let t_from = t_end - TRACE_HOURS * 3600.0;
    let keep: Vec<usize> = (0..t_s.len()).filter(|&i| t_s[i] >= t_from).collect();
    let pick = |v: &[f64]| keep.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    let (t_s, meas, truth, est) = (pick(&t_s), pick(&meas), pick(&truth), pick(&est));
    let first_k = keep.first().map_or(0.0, |&i| k[i]);
    // Zone names in state order, from the trace's columns, for the residual legends.
    let zones: Vec<String> = trace
        .header()
        .iter()
        .filter_map(|h| h.strip_prefix("t_zone_")?.strip_suffix("_meas_c"))
        .map(str::to_string)
        .collect();
    let label = |name: &str| -> String {
        let indexed = |prefix: &str| {
            name.strip_prefix(prefix)?
                .strip_suffix(']')?
                .parse::<usize>()
                .ok()
                .and_then(|i| zones.get(i))
        };
        match (indexed("T_z["), indexed("T_sh[")) {
            (Some(z), _) => format!("T_z {z}"),
            (_, Some(z)) => format!("T_sh {z}"),
            _ => name.to_string(),
        }
    };

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1500, 1050)).into_drawing_area();
        root.fill(&WHITE).map_err(draw)?;
        let (top, bottom) = root.split_vertically(520);
        let (top, by_hour) = top.split_horizontally(1000);
        hour_panel(&by_hour, report)?;
        // Top: T_sc over the last day of identification.
        let axis = TimeAxis::for_span(TRACE_HOURS);
        let x = axis.values(&t_s, t_from);
        let (y0, y1) = plot::finite_range([&meas[..], &truth[..], &est[..]], 0.05, 2.0);
        let conv = match report.convergence_step {
            Some(c) => format!("converged at sample {c}"),
            None => "did not meet the convergence criterion".to_string(),
        };
        let mut chart = ChartBuilder::on(&top)
            .caption(
                format!(
                    "Cooling-coil supply T_sc over the last {TRACE_HOURS:.0} h of identification \
                     (from sample {first_k:.0}; {conv})"
                ),
                (FONT, CAPTION_PX),
            )
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..TRACE_HOURS / axis.hours_per_unit, y0..y1)
            .map_err(draw)?;
        plot::mesh(
            &mut chart,
            &format!("time, {} (end of identification at the right)", axis.unit),
            "T_sc, °C",
        )
        .map_err(draw)?;
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(
                x.iter()
                    .zip(&meas)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(&a, &b)| Circle::new((a, b), 2, grey.filled())),
            )
            .map_err(draw)?
            .label("measured (noisy)")
            .legend(move |(x, y)| Circle::new((x + 11, y), 3, grey.filled()));
        plot::line(
            &mut chart,
            &x,
            &truth,
            BLACK.stroke_width(2),
            Some("true (noise-free plant)"),
        )
        .map_err(draw)?;
        plot::line(
            &mut chart,
            &x,
            &est,
            RGBColor(210, 40, 40).stroke_width(2),
            Some("MHE estimate"),
        )
        .map_err(draw)?;
        plot::legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(draw)?;

        // Bottom: residual mean ± std per horizon step, by output group.
        let panels = bottom.split_evenly((1, 3));
        // (title, output-name prefix): the zones, the coil, the reheat supplies.
        let groups = [
            ("zone air temperatures T_z", "T_z["),
            ("cooling supply T_sc", "T_sc"),
            ("reheat supplies T_sh", "T_sh["),
        ];
        for (panel, (title, prefix)) in panels.iter().zip(groups) {
            let outputs: Vec<_> = report
                .residuals
                .iter()
                .filter(|r| r.name.starts_with(prefix))
                .collect();
            let h = outputs.first().map_or(0, |r| r.mean.len());
            let xh: Vec<f64> = (1..=h).map(|s| s as f64 * dt_s / 3600.0).collect();
            let lo: Vec<Vec<f64>> = outputs
                .iter()
                .map(|r| r.mean.iter().zip(&r.std).map(|(m, s)| m - s).collect())
                .collect();
            let hi: Vec<Vec<f64>> = outputs
                .iter()
                .map(|r| r.mean.iter().zip(&r.std).map(|(m, s)| m + s).collect())
                .collect();
            let (y0, y1) =
                plot::finite_range(lo.iter().chain(&hi).map(|v| v.as_slice()), 0.08, 0.5);
            let x1 = xh.last().copied().unwrap_or(1.0);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("prediction residual, {title}"),
                    (FONT, LABEL_PX + 2),
                )
                .margin(14)
                .x_label_area_size(48)
                .y_label_area_size(64)
                .build_cartesian_2d(0.0..x1, y0..y1)
                .map_err(draw)?;
            plot::mesh(&mut chart, "prediction horizon, h", "predicted − true, K").map_err(draw)?;
            for (i, r) in outputs.iter().enumerate() {
                let c = plot::series_colour(i);
                plot::band(&mut chart, &xh, &lo[i], &hi[i], c.mix(0.12), None).map_err(draw)?;
                plot::line(
                    &mut chart,
                    &xh,
                    &r.mean,
                    c.stroke_width(2),
                    Some(&label(&r.name)),
                )
                .map_err(draw)?;
            }
            if let Some(note) = missing_residuals(&outputs) {
                // An empty panel without a word reads as a drawing bug.
                chart
                    .draw_series(std::iter::once(Text::new(
                        note,
                        (0.04 * x1, 0.5 * (y0 + y1)),
                        (FONT, LABEL_PX).into_font(),
                    )))
                    .map_err(draw)?;
            } else {
                plot::legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(draw)?;
            }
        }
        root.present().map_err(draw)?;
    }
    Ok(svg)
}

/// The median 4-hour RMSE of the prediction starts in each hour of the day (zones and
/// T_sc, every start of the run), against the convergence threshold: where in the day the
/// model predicts worst (the morning start-up, for a zone model without thermal mass).
fn hour_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    report: &IdentificationReport,
) -> Result<(), FigureError> {
    let by_hour = &report.rmse_by_hour_k;
    let threshold = report.convergence_threshold_k;
    let finite_max = by_hour
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(threshold, f64::max);
    // Headroom for the legend above the tallest bar.
    let y1 = 1.4 * finite_max;
    let last = match report.daily.last() {
        Some(d) => format!(
            "last day: median {:.2} K, {:.0} % under",
            d.median_rmse_k,
            100.0 * d.share_below_threshold
        ),
        None => "no day scored".to_string(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            "4-hour prediction RMSE by hour of day",
            (FONT, LABEL_PX + 2),
        )
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..24.0, 0.0..y1)
        .map_err(draw)?;
    plot::mesh(
        &mut chart,
        &format!("start hour ({last})"),
        "median RMSE, K",
    )
    .map_err(draw)?;
    let blue = RGBColor(31, 119, 180);
    chart
        .draw_series(
            by_hour
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(h, &v)| {
                    let h = h as f64;
                    Rectangle::new(
                        [(h + 0.1, 0.0), (h + 0.9, v.min(y1))],
                        blue.mix(0.7).filled(),
                    )
                }),
        )
        .map_err(draw)?
        .label("median over the starts in that hour")
        .legend(move |(x, y)| Rectangle::new([(x + 5, y - 5), (x + 17, y + 5)], blue.filled()));
    chart
        .draw_series(LineSeries::new(
            [(0.0, threshold), (24.0, threshold)],
            RGBColor(210, 40, 40).stroke_width(2),
        ))
        .map_err(draw)?
        .label(format!("convergence threshold {threshold} K"))
        .legend(|(x, y)| {
            PathElement::new([(x, y), (x + 22, y)], RGBColor(210, 40, 40).stroke_width(2))
        });
    plot::legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(draw)?;
    Ok(())
}

/// Why a residual panel has nothing to draw, if it has nothing: no such outputs in the
/// report, or no finite residual (every prediction from every start diverged, as the
/// `paper` form's can from random parameters).
fn missing_residuals(outputs: &[&OutputResiduals]) -> Option<&'static str> {
    if outputs.is_empty() {
        Some("no residuals in the report")
    } else if outputs
        .iter()
        .all(|r| r.mean.iter().chain(&r.std).all(|v| !v.is_finite()))
    {
        Some("no finite residual: every prediction diverged")
    } else {
        None
    }
}

fn draw(e: impl std::fmt::Display) -> FigureError {
    FigureError::draw(Path::new("estimation.png"), e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residuals(mean: Vec<f64>, std: Vec<f64>) -> OutputResiduals {
        OutputResiduals {
            name: "T_sc".into(),
            mean,
            std,
        }
    }

    #[test]
    fn an_empty_residual_panel_says_why() {
        assert_eq!(missing_residuals(&[]), Some("no residuals in the report"));
        let diverged = residuals(vec![f64::NAN; 3], vec![f64::NAN; 3]);
        assert_eq!(
            missing_residuals(&[&diverged]),
            Some("no finite residual: every prediction diverged")
        );
        // One finite value anywhere is something to draw.
        let partial = residuals(vec![f64::NAN, 0.2, f64::NAN], vec![f64::NAN; 3]);
        assert_eq!(missing_residuals(&[&diverged, &partial]), None);
    }
}
