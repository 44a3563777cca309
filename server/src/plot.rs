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
