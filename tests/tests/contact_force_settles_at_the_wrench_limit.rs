//! Paper Fig. 8: approaching a rigid surface at 2 cm/s, the contact force settles within ±15 %
//! of the wrench limit F_m,z ∈ {5, 10} N for every stiffness 500–2500 N/m, its unfiltered peak
//! at most 30 % over and its filtered peak (the force record's measure) within the controller's
//! tolerance. Also draws the ten curves to target/figures/fig8_contact_force.png.

use robot_bridge::CONTROLLER_TOLERANCE;
use studio_server::experiments::contact_force::{self, ContactForceSettings};

#[test]
fn contact_force_settles_at_the_limit_for_every_stiffness() {
    let cases =
        contact_force::run_all(&ContactForceSettings::default()).expect("the experiment runs");
    assert_eq!(cases.len(), 10);
    let png = studio_tests::figures_dir().join("fig8_contact_force.png");
    studio_server::plot::contact_force_png(&cases, &png).expect("the plot draws");
    let mut failures = Vec::new();
    for c in &cases {
        let limit = c.wrench_limit_n;
        if c.contact_time_secs.is_none() {
            failures.push(format!(
                "F_m {limit} K {}: never touched the surface",
                c.stiffness_n_per_m
            ));
        }
        if (c.steady_force_n - limit).abs() > 0.15 * limit {
            failures.push(format!(
                "F_m {limit} K {}: steady {:.2} N",
                c.stiffness_n_per_m, c.steady_force_n
            ));
        }
        if c.peak_force_n > 1.3 * limit {
            failures.push(format!(
                "F_m {limit} K {}: peak {:.2} N",
                c.stiffness_n_per_m, c.peak_force_n
            ));
        }
        if c.filtered_peak_force_n > (1.0 + CONTROLLER_TOLERANCE) * limit
            || c.filtered_peak_force_n < 0.85 * limit
        {
            failures.push(format!(
                "F_m {limit} K {}: filtered peak {:.2} N",
                c.stiffness_n_per_m, c.filtered_peak_force_n
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    let worst_peak = cases
        .iter()
        .map(|c| c.peak_force_n / c.wrench_limit_n)
        .fold(0.0, f64::max);
    eprintln!(
        "worst peak / limit = {worst_peak:.3}; plot: {}",
        png.display()
    );
    assert!(
        std::fs::metadata(&png)
            .map(|m| m.len() > 10_000)
            .unwrap_or(false),
        "the PNG has content"
    );
}
