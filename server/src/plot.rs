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
                BoundarySource::Zvc | BoundarySource::Edited => ZVC_COLOR,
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
    if let Some(w) = &seg.withdrawal {
        chart
            .draw_series([Rectangle::new(
                [(w.start as f64, 0.3), (w.end as f64, 0.7)],
                RGBColor(0xe4, 0xe4, 0xe4).filled(),
            )])
            .map_err(|e| err(path, e))?;
        chart
            .draw_series([Text::new(
                "let go, withdraw",
                (w.start as f64 + 10.0, 0.6),
                ("sans-serif", 15),
            )])
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}

/// One run's contact force against time: the filtered force on each end-effector axis, the
/// wrench limit in effect and the controller's tolerance above it, a line where each node
/// started (labelled with its id and kind), where a funnel began, and a correction request.
pub fn run_png(
    outcome: &crate::eval::TrialOutcome,
    task: &str,
    path: &Path,
) -> Result<(), PlotError> {
    use lfd::executor::ExecEvent;
    let trace = &outcome.trace;
    if trace.is_empty() {
        return Err(err(path, "the run kept no force trace"));
    }
    let t0 = trace[0].time_secs;
    let t_end = trace[trace.len() - 1].time_secs - t0;
    let tol = 1.0 + robot_bridge::CONTROLLER_TOLERANCE;
    let f_max = trace
        .iter()
        .flat_map(|s| s.force_n)
        .map(f64::abs)
        .fold(0.0, f64::max);
    let l_max = trace
        .iter()
        .flat_map(|s| s.limit_n)
        .filter(|l| l.is_finite())
        .fold(0.0, f64::max);
    let y_max = f_max.max(l_max * tol) * 1.2;
    let root = BitMapBackend::new(path, (1500, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (head, rest) = root.split_vertically(40);
    let (body, side) = rest.split_horizontally(1250);
    let verdict = if outcome.success {
        "completed".to_string()
    } else {
        format!(
            "failed: {}",
            outcome.failure.as_deref().unwrap_or("unknown")
        )
    };
    head.titled(
        &format!(
            "{task} {} seed {} ({}): {verdict}; largest force {:.0} % of F_m in {}",
            outcome.variant,
            outcome.seed,
            outcome.method.name(),
            100.0 * outcome.force.max_ratio,
            outcome.force_node.as_deref().unwrap_or("no node")
        ),
        ("sans-serif", 20),
    )
    .map_err(|e| err(path, e))?;
    let mut chart = ChartBuilder::on(&body)
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end.max(1.0), 0.0..y_max.max(1.0))
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("time since the start of the run [s]")
        .y_desc("|contact force| per EE axis, 20 ms low-pass [N]")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| err(path, e))?;
    // The limit in effect (the largest over the three axes) and the tolerance above it.
    let limit = |s: &crate::drive::ForceSample| s.limit_n.iter().copied().fold(0.0, f64::max);
    chart
        .draw_series(LineSeries::new(
            trace.iter().map(|s| (s.time_secs - t0, limit(s))),
            BLACK.stroke_width(1),
        ))
        .map_err(|e| err(path, e))?;
    let pts: Vec<(f64, f64)> = trace
        .iter()
        .map(|s| (s.time_secs - t0, limit(s) * tol))
        .collect();
    chart
        .draw_series(DashedLineSeries::new(
            pts,
            6,
            4,
            RED.mix(0.7).stroke_width(1),
        ))
        .map_err(|e| err(path, e))?;
    for axis in 0..3 {
        chart
            .draw_series(LineSeries::new(
                trace
                    .iter()
                    .map(|s| (s.time_secs - t0, s.force_n[axis].abs())),
                PALETTE[axis].stroke_width(2),
            ))
            .map_err(|e| err(path, e))?;
    }
    // The legend beside the chart, where it hides nothing.
    let tolerance = format!(
        "F_m + tolerance ({:.0} %)",
        100.0 * robot_bridge::CONTROLLER_TOLERANCE
    );
    let entries: [(&str, RGBColor, bool); 5] = [
        ("|f_x| (EE frame)", PALETTE[0], true),
        ("|f_y|", PALETTE[1], true),
        ("|f_z|", PALETTE[2], true),
        ("F_m in effect", BLACK, true),
        (&tolerance, RED, false),
    ];
    for (k, (label, color, solid)) in entries.iter().enumerate() {
        let y = 40 + 26 * k as i32;
        let style = color.mix(if *solid { 1.0 } else { 0.7 }).stroke_width(2);
        if *solid {
            side.draw(&PathElement::new([(10, y), (40, y)], style))
                .map_err(|e| err(path, e))?;
        } else {
            for x in [10, 22, 34] {
                side.draw(&PathElement::new([(x, y), (x + 6, y)], style))
                    .map_err(|e| err(path, e))?;
            }
        }
        side.draw(&Text::new(
            label.to_string(),
            (48, y - 8),
            ("sans-serif", 15).into_font(),
        ))
        .map_err(|e| err(path, e))?;
    }
    // Nodes, funnels, the correction request.
    let mut marks: Vec<(f64, String, RGBColor, bool)> = Vec::new();
    for e in &outcome.events {
        match e {
            ExecEvent::NodeStarted {
                node,
                kind,
                time_secs,
            } => {
                let k = match kind {
                    lfd::policy::PrimitiveKind::FreeSpace => "free space",
                    lfd::policy::PrimitiveKind::Plane => "plane",
                    lfd::policy::PrimitiveKind::Translation => "translation",
                    lfd::policy::PrimitiveKind::Rotation => "rotation",
                };
                marks.push((*time_secs - t0, format!("{node} {k}"), BLACK, true));
            }
            ExecEvent::FunnelStarted { time_secs, .. } => marks.push((
                *time_secs - t0,
                "funnel".into(),
                RGBColor(0x80, 0x80, 0x80),
                false,
            )),
            ExecEvent::CorrectionRequested(r) => {
                marks.push((r.time_secs - t0, "correction requested".into(), RED, true))
            }
            _ => {}
        }
    }
    for (k, (t, label, color, solid)) in marks.iter().enumerate() {
        let line = [(*t, 0.0), (*t, y_max)];
        if *solid {
            chart
                .draw_series(LineSeries::new(line, color.mix(0.6).stroke_width(1)))
                .map_err(|e| err(path, e))?;
        } else {
            chart
                .draw_series(DashedLineSeries::new(
                    line,
                    3,
                    3,
                    color.mix(0.6).stroke_width(1),
                ))
                .map_err(|e| err(path, e))?;
        }
        // Labels alternate between two heights so that neighbours do not overlap.
        let y = y_max * if k % 2 == 0 { 0.985 } else { 0.935 };
        chart
            .draw_series([Text::new(
                label.clone(),
                (*t + t_end * 0.004, y),
                ("sans-serif", 14).into_font().color(color),
            )])
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}
