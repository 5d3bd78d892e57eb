//! `control.png`, the paper's Fig. 3: per controller the zone air temperatures in the
//! comfort band and the reheat valve fractions, then the ambient and supply
//! temperatures of every controller and the solar and internal loads.

use std::path::Path;

use plotters::prelude::*;

use super::plot::{self, TimeAxis, CAPTION_PX, FONT, LABEL_PX, TICK_PX};
use super::{CsvTable, FigureError};

/// One controller's trajectory as the figure needs it.
struct Run {
    name: String,
    x: Vec<f64>,
    t_heat: Vec<f64>,
    t_cool: Vec<f64>,
    zones: Vec<(String, Vec<f64>)>,
    valves: Vec<(String, Vec<f64>)>,
    t_amb: Vec<f64>,
    t_sc: Vec<f64>,
    t_sh_mean: Vec<f64>,
    ghi: Vec<f64>,
    q_int_kw: Vec<f64>,
}

impl Run {
    fn read(name: &str, table: &CsvTable, t0_s: f64, axis: TimeAxis) -> Result<Self, FigureError> {
        let t_s = table.column("t_s")?;
        let sh = table.columns_with_prefix("t_sh_true_c_")?;
        let t_sh_mean = (0..t_s.len())
            .map(|i| sh.iter().map(|(_, v)| v[i]).sum::<f64>() / sh.len().max(1) as f64)
            .collect();
        Ok(Self {
            name: name.to_string(),
            x: axis.values(&t_s, t0_s),
            t_heat: table.column("t_heat_c")?,
            t_cool: table.column("t_cool_c")?,
            zones: table.columns_with_prefix("t_zone_true_c_")?,
            valves: table.columns_with_prefix("v_h_")?,
            t_amb: table.column("t_amb_c")?,
            t_sc: table.column("t_sc_true_c")?,
            t_sh_mean,
            ghi: table.column("ghi_w_per_m2")?,
            // Files written before the column existed draw no internal-gains line.
            q_int_kw: table
                .column_if_present("q_int_kw")?
                .unwrap_or_else(|| vec![f64::NAN; t_s.len()]),
        })
    }
}

/// Draws the control figure from the controllers' trajectories `(name, table)`, with
/// time measured from `t0_s` (the control start); returns the SVG text.
pub fn control_svg(runs: &[(String, CsvTable)], t0_s: f64) -> Result<String, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::draw(
            Path::new("control.png"),
            "no controller trajectory to draw",
        ));
    }
    let span_h = runs.iter().map(|(_, t)| t.len() as f64).fold(0.0, f64::max);
    let first_t = runs[0].1.column("t_s")?;
    let dt_h = if first_t.len() > 1 {
        (first_t[1] - first_t[0]) / 3600.0
    } else {
        1.0
    };
    let axis = TimeAxis::for_span(span_h * dt_h);
    let runs: Vec<Run> = runs
        .iter()
        .map(|(n, t)| Run::read(n, t, t0_s, axis))
        .collect::<Result<_, _>>()?;
    let x_max = runs
        .iter()
        .flat_map(|r| r.x.last().copied())
        .fold(0.0, f64::max)
        .max(1e-6);
    let x_desc = format!("time since the control start, {}", axis.unit);
    let (z0, z1) = plot::finite_range(
        runs.iter()
            .flat_map(|r| r.zones.iter().map(|(_, v)| v.as_slice()))
            .chain(runs.iter().flat_map(|r| [&r.t_heat[..], &r.t_cool[..]])),
        0.04,
        4.0,
    );

    let row_px = 330u32;
    let rows = runs.len() as u32 + 1;
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (1800, rows * row_px + 50)).into_drawing_area();
        root.fill(&WHITE).map_err(draw)?;
        let root = root
            .titled(
                "Closed loop: zone temperatures, reheat valves, supply temperatures and loads",
                (FONT, CAPTION_PX + 4),
            )
            .map_err(draw)?;
        let areas = root.split_evenly((rows as usize, 1));
        for (area, r) in areas.iter().zip(&runs) {
            let (left, right) = area.split_horizontally(1080);
            let mut chart = chart_on(
                &left,
                &format!("{}: zone air temperatures", r.name),
                (0.0, x_max),
                (z0, z1),
            )?;
            plot::mesh(&mut chart, &x_desc, "T_z, °C").map_err(draw)?;
            plot::band(
                &mut chart,
                &r.x,
                &r.t_heat,
                &r.t_cool,
                RGBColor(60, 170, 90).mix(0.15),
                Some("comfort band"),
            )
            .map_err(draw)?;
            plot::named_lines(&mut chart, &r.x, &r.zones).map_err(draw)?;

            let mut chart = chart_on(
                &right,
                &format!("{}: reheat valves", r.name),
                (0.0, x_max),
                (-0.03, 1.03),
            )?;
            plot::mesh(&mut chart, &x_desc, "valve fraction v_h").map_err(draw)?;
            plot::named_lines(&mut chart, &r.x, &r.valves).map_err(draw)?;
        }

        let (left, right) = areas[runs.len()].split_horizontally(1080);
        let (t0, t1) = plot::finite_range(
            runs.iter()
                .flat_map(|r| [&r.t_amb[..], &r.t_sc[..], &r.t_sh_mean[..]]),
            0.04,
            5.0,
        );
        let mut chart = chart_on(
            &left,
            "ambient, cooling-supply and mean reheat-supply temperatures",
            (0.0, x_max),
            (t0, t1),
        )?;
        plot::mesh(&mut chart, &x_desc, "T, °C").map_err(draw)?;
        let r0 = &runs[0];
        plot::line(
            &mut chart,
            &r0.x,
            &r0.t_amb,
            BLACK.stroke_width(2),
            Some("T_amb"),
        )
        .map_err(draw)?;
        for (i, r) in runs.iter().enumerate() {
            let c = plot::controller_colour(&r.name, i);
            plot::line(
                &mut chart,
                &r.x,
                &r.t_sc,
                c.stroke_width(2),
                Some(&format!("T_sc {}", r.name)),
            )
            .map_err(draw)?;
            plot::line(
                &mut chart,
                &r.x,
                &r.t_sh_mean,
                c.mix(0.45).stroke_width(2),
                Some(&format!("mean T_sh {}", r.name)),
            )
            .map_err(draw)?;
        }
        plot::legend(&mut chart, SeriesLabelPosition::UpperRight).map_err(draw)?;

        let (_, g1) = plot::finite_range([&r0.ghi[..]], 0.0, 100.0);
        let (_, q1) = plot::finite_range([&r0.q_int_kw[..]], 0.0, 1.0);
        let mut chart = ChartBuilder::on(&right)
            .caption("solar and internal loads", (FONT, LABEL_PX + 2))
            .margin(12)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .right_y_label_area_size(64)
            .build_cartesian_2d(0.0..x_max, 0.0..g1 * 1.08)
            .map_err(draw)?
            .set_secondary_coord(0.0..x_max, 0.0..q1 * 1.08);
        chart
            .configure_mesh()
            .light_line_style(TRANSPARENT)
            .bold_line_style(BLACK.mix(0.08))
            .x_desc(x_desc.as_str())
            .y_desc("global horizontal irradiance, W/m²")
            .x_label_formatter(&plot::tick)
            .y_label_formatter(&plot::tick)
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, LABEL_PX))
            .draw()
            .map_err(draw)?;
        chart
            .configure_secondary_axes()
            .y_desc("internal gains (all zones), kW")
            .y_label_formatter(&plot::tick)
            .label_style((FONT, TICK_PX))
            .axis_desc_style((FONT, LABEL_PX))
            .draw()
            .map_err(draw)?;
        let sun = RGBColor(230, 160, 0);
        let people = RGBColor(120, 60, 160);
        for seg in plot::segments(&r0.x, &r0.ghi) {
            chart
                .draw_series(LineSeries::new(seg, sun.stroke_width(2)))
                .map_err(draw)?;
        }
        for seg in plot::segments(&r0.x, &r0.q_int_kw) {
            chart
                .draw_secondary_series(LineSeries::new(seg, people.stroke_width(2)))
                .map_err(draw)?;
        }
        // Legend entries drawn by hand: plotters keeps one legend per coordinate system.
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())
            .map_err(draw)?
            .label("GHI (left)")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], sun.stroke_width(3)));
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), u32>>())
            .map_err(draw)?
            .label("internal gains (right)")
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], people.stroke_width(3))
            });
        plot::legend(&mut chart, SeriesLabelPosition::UpperLeft).map_err(draw)?;
        root.present().map_err(draw)?;
    }
    Ok(svg)
}

fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<plot::Chart<'a, DB>, FigureError> {
    ChartBuilder::on(area)
        .caption(caption, (FONT, LABEL_PX + 2))
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(draw)
}

fn draw(e: impl std::fmt::Display) -> FigureError {
    FigureError::draw(Path::new("control.png"), e.to_string())
}
