//! Plots for people (and for our own eyes): PNG via plotters.

use std::path::Path;

use plotters::prelude::*;

use crate::experiments::contact_force::ContactForceCase;

/// Errors while drawing a plot.
#[derive(Debug, thiserror::Error)]
#[error("plot {path}: {reason}")]
pub struct PlotError {
    pub path: String,
    pub reason: String,
}

fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
];

/// The paper's Fig. 8: contact force against time, one panel per wrench limit, one curve per
/// stiffness, the limit as a dashed line.
pub fn contact_force_png(cases: &[ContactForceCase], path: &Path) -> Result<(), PlotError> {
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (title, body) = root.split_vertically(40);
    title
        .titled(
            "Contact force approaching a rigid surface at 2 cm/s (paper Fig. 8, simulated cell)",
            ("sans-serif", 22),
        )
        .map_err(|e| err(path, e))?;
    let mut limits: Vec<f64> = cases.iter().map(|c| c.wrench_limit_n).collect();
    limits.sort_by(f64::total_cmp);
    limits.dedup();
    let panels = body.split_evenly((1, limits.len().max(1)));
    for (panel, limit) in panels.iter().zip(&limits) {
        let mine: Vec<&ContactForceCase> = cases
            .iter()
            .filter(|c| c.wrench_limit_n == *limit)
            .collect();
        let t_max = mine
            .iter()
            .map(|c| c.force_n.len() as f64 * c.sample_period_secs)
            .fold(0.0, f64::max);
        let y_max = mine
            .iter()
            .map(|c| c.peak_force_n)
            .fold(limit * 1.3, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("wrench limit F_m,z = {limit} N"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t_max, -0.5..y_max)
            .map_err(|e| err(path, e))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc("contact force F_z [N]")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, *limit), (t_max, *limit)],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(|e| err(path, e))?
            .label("F_m")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
        for (i, c) in mine.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let pts = c
                .force_n
                .iter()
                .enumerate()
                .map(|(k, f)| (k as f64 * c.sample_period_secs, *f));
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| err(path, e))?
                .label(format!("K = {} N/m", c.stiffness_n_per_m))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}

const FORCE_COLOR: RGBColor = RGBColor(0x7b, 0x3f, 0xbf); // purple, as the paper's Fig. 3
const GRIPPER_COLOR: RGBColor = RGBColor(0xf0, 0x8c, 0x00); // orange
const ZVC_COLOR: RGBColor = RGBColor(0x00, 0xa8, 0xc8); // cyan

/// The paper's Fig. 3 layout for one segmented demonstration: denoised force, gripper state
/// and positions against waypoint index, candidate boundaries as vertical lines (purple force,
/// orange gripper, cyan ZVC; dashed and faint when merged away), and the final segments below.
pub fn segmentation_png(
    seg: &lfd::Segmentation,
    title: &str,
    path: &Path,
) -> Result<(), PlotError> {
    use lfd::segmentation::{BoundarySource, SegmentLabel};
    let n = seg.time_secs.len().max(2);
    let root = BitMapBackend::new(path, (1400, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (head, body) = root.split_vertically(40);
    head.titled(title, ("sans-serif", 22))
        .map_err(|e| err(path, e))?;
    let areas = body.split_by_breakpoints([] as [i32; 0], [230, 400, 700]);
    let x_range = 0.0..(n as f64);
    let draw_bounds = |chart: &mut ChartContext<
        '_,
        BitMapBackend<'_>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
                       y0: f64,
                       y1: f64|
     -> Result<(), PlotError> {
        for b in &seg.boundaries {
            let color = match b.source {
                BoundarySource::ForceRising | BoundarySource::ForceFalling => FORCE_COLOR,
                BoundarySource::Gripper => GRIPPER_COLOR,
                BoundarySource::Zvc => ZVC_COLOR,
            };
            let x = b.index as f64;
            if b.survived {
                chart
                    .draw_series(LineSeries::new([(x, y0), (x, y1)], color.stroke_width(2)))
                    .map_err(|e| err(path, e))?;
            } else {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(x, y0), (x, y1)],
                        5,
                        5,
                        color.mix(0.45).stroke_width(1),
                    ))
                    .map_err(|e| err(path, e))?;
            }
        }
        Ok(())
    };
    // Force.
    let f_max = seg.force_n.iter().copied().fold(12.0, f64::max) * 1.05;
    let mut chart = ChartBuilder::on(&areas[0])
        .margin(10)
        .x_label_area_size(20)
        .y_label_area_size(60)
        .build_cartesian_2d(x_range.clone(), 0.0..f_max)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .y_desc("force [N]")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))?;
    chart
        .draw_series(LineSeries::new(
            seg.force_n.iter().enumerate().map(|(i, f)| (i as f64, *f)),
            BLACK.mix(0.25),
        ))
        .map_err(|e| err(path, e))?
        .label("force norm")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.25)));
    chart
        .draw_series(LineSeries::new(
            seg.denoised_force_n
                .iter()
                .enumerate()
                .map(|(i, f)| (i as f64, *f)),
            FORCE_COLOR.stroke_width(2),
        ))
        .map_err(|e| err(path, e))?
        .label("TVD")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], FORCE_COLOR.stroke_width(2)));
    draw_bounds(&mut chart, 0.0, f_max)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(path, e))?;
    // Gripper.
    let mut chart = ChartBuilder::on(&areas[1])
        .margin(10)
        .x_label_area_size(20)
        .y_label_area_size(60)
        .build_cartesian_2d(x_range.clone(), -0.05..1.05)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .y_desc("gripper g")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))?;
    chart
        .draw_series(LineSeries::new(
            seg.gripper_g
                .iter()
                .enumerate()
                .map(|(i, g)| (i as f64, *g)),
            GRIPPER_COLOR.stroke_width(2),
        ))
        .map_err(|e| err(path, e))?;
    draw_bounds(&mut chart, -0.05, 1.05)?;
    // Positions.
    let (lo, hi) = seg
        .positions_m
        .iter()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    let (lo, hi) = if lo < hi {
        (lo - 0.02, hi + 0.02)
    } else {
        (-1.0, 1.0)
    };
    let mut chart = ChartBuilder::on(&areas[2])
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(x_range.clone(), lo..hi)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("waypoint")
        .y_desc("position [m]")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))?;
    for (axis, (name, color)) in [("x", PALETTE[0]), ("y", PALETTE[2]), ("z", PALETTE[3])]
        .iter()
        .enumerate()
    {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                seg.positions_m
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i as f64, p[axis])),
                color.stroke_width(2),
            ))
            .map_err(|e| err(path, e))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    draw_bounds(&mut chart, lo, hi)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(path, e))?;
    // Final segments.
    let mut chart = ChartBuilder::on(&areas[3])
        .margin(10)
        .y_label_area_size(60)
        .build_cartesian_2d(x_range, 0.0..1.0)
        .map_err(|e| err(path, e))?;
    for (i, s) in seg.segments.iter().enumerate() {
        let color = match s.label {
            SegmentLabel::FreeSpace => RGBColor(0xd9, 0xe8, 0xf5),
            SegmentLabel::InContact => RGBColor(0xf6, 0xd5, 0xc8),
        };
        chart
            .draw_series([Rectangle::new(
                [(s.start as f64, 0.15), (s.end as f64, 0.85)],
                color.filled(),
            )])
            .map_err(|e| err(path, e))?;
        let label = match s.label {
            SegmentLabel::FreeSpace => "free",
            SegmentLabel::InContact => "contact",
        };
        chart
            .draw_series([Text::new(
                format!("{} {label}", i + 1),
                (s.start as f64 + 10.0, 0.6),
                ("sans-serif", 15),
            )])
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}
