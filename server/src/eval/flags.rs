//! How trials run, as flags: the command line's (`--no-plane-servo`, `--light extra`, …) and a
//! suite file's cells' `options` (`no_plane_servo = true`, `light = "extra"`) are one struct,
//! checked the same way into [`TrialOptions`].

use serde::{Deserialize, Serialize};

use super::trial::TrialOptions;
use crate::tasks::{Sensor, Task};

/// How trials run (`studio run`, `studio eval`, `studio correct`; a suite file's `options`, the
/// same names in snake case).
#[derive(clap::Args, Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialFlags {
    /// Keep the fixtures where the scene puts them.
    #[arg(long)]
    pub fixed_fixtures: bool,
    /// Approach expected contacts at this speed, m/s (default: the task profile's, 0.02 or the
    /// door locks' 0.01; Table I's twist limit is 0.03).
    #[arg(long)]
    pub approach_speed: Option<f64>,
    /// The F/T sensor the trials read with: `wrist` (noise, offset and drift drawn from each
    /// trial's seed, tared at rest) or `ideal`.
    #[arg(long, value_enum, default_value_t = Sensor::Wrist)]
    pub sensor: Sensor,
    /// Draw the fixtures' pose from these ranges instead of the task file's: `XY_M,YAW_DEG`
    /// (each trial moves the task's fixture bodies by up to ±XY_M in x and y and ±YAW_DEG
    /// about the vertical; e.g. `0.03,15` for the puzzle board).
    #[arg(long, value_delimiter = ',', value_name = "XY_M,YAW_DEG")]
    pub fixture_range: Vec<f64>,
    /// The wrist camera's light: `default`, or `extra` for the appendix's extra light from the
    /// side (the policy's reference features were taken in the default light).
    #[arg(long, default_value = "default")]
    pub light: String,
    /// Align on every reference feature, not only those vision-based augmentation kept (the
    /// ablation of Table VI).
    #[arg(long)]
    pub no_vision_augmentation: bool,
    /// Replay free-space nodes unaligned (the ablation that leaves finding the hole to the
    /// plane's servo and spiral).
    #[arg(long)]
    pub no_free_space_alignment: bool,
    /// Plane nodes go straight from their replay to the spiral search, without servoing.
    #[arg(long)]
    pub no_plane_servo: bool,
    /// Plane nodes end with their replay (and servo), without the spiral search.
    #[arg(long)]
    pub no_spiral: bool,
    /// Plane nodes slide on where the surface gives way, stopped only by breaking-contact
    /// (no hold while a part drops into a hole). With `--no-plane-servo --no-spiral`: the
    /// free-space and plane trajectories replayed alone (paper Table III's remark).
    #[arg(long)]
    pub no_plane_hold: bool,
    /// Start every rotation node about a fitted axis from a wrong model: `TILT_DEG,OFFSET_M`
    /// (its axis tilted, its point moved across it, each the way the trial's seed draws; the
    /// paper's Fig. 10 is `20,0.1`).
    #[arg(long, value_delimiter = ',', value_name = "TILT_DEG,OFFSET_M")]
    pub rotation_model_error: Vec<f64>,
    /// Rotation nodes turn about the model they start with and never update it (the
    /// fixed-axis comparison of Fig. 10).
    #[arg(long)]
    pub fixed_axis: bool,
}

impl TrialFlags {
    /// `task` with the fixture ranges `--fixture-range` asks for (unchanged without it).
    pub fn apply_to(&self, task: &mut Task) -> anyhow::Result<()> {
        let [xy, yaw] = match self.fixture_range.as_slice() {
            [] => return Ok(()),
            [xy, yaw] => [*xy, *yaw],
            other => anyhow::bail!("--fixture-range: give XY_M,YAW_DEG, not {other:?}"),
        };
        if self.fixed_fixtures {
            anyhow::bail!("--fixture-range: not with --fixed-fixtures");
        }
        if !(xy.is_finite() && (0.0..=0.1).contains(&xy)) {
            anyhow::bail!("--fixture-range: XY_M {xy} is outside [0, 0.1] m");
        }
        if !(yaw.is_finite() && (0.0..=45.0).contains(&yaw)) {
            anyhow::bail!("--fixture-range: YAW_DEG {yaw} is outside [0, 45]°");
        }
        let Some(f) = task.file.initial.fixture_offset.as_mut() else {
            anyhow::bail!(
                "--fixture-range: task '{}' declares no fixture bodies (initial.fixture_offset)",
                task.file.name
            );
        };
        f.xy_m = xy;
        f.yaw_deg = yaw;
        Ok(())
    }

    /// The trial options these ask for, checked.
    pub fn options(&self) -> anyhow::Result<TrialOptions> {
        if let Some(v) = self.approach_speed
            && !(v > 0.0 && v <= 0.1)
        {
            anyhow::bail!("--approach-speed: {v} m/s is outside (0, 0.1]");
        }
        let extra_light = match self.light.as_str() {
            "default" => false,
            "extra" => true,
            other => anyhow::bail!("--light: '{other}' is neither 'default' nor 'extra'"),
        };
        let rotation_model_error = match self.rotation_model_error.as_slice() {
            [] => None,
            [tilt, off] => {
                if !(tilt.is_finite() && (0.0..=45.0).contains(tilt)) {
                    anyhow::bail!("--rotation-model-error: TILT_DEG {tilt} is outside [0, 45]°");
                }
                if !(off.is_finite() && (0.0..=0.3).contains(off)) {
                    anyhow::bail!("--rotation-model-error: OFFSET_M {off} is outside [0, 0.3] m");
                }
                Some([*tilt, *off])
            }
            other => anyhow::bail!("--rotation-model-error: give TILT_DEG,OFFSET_M, not {other:?}"),
        };
        Ok(TrialOptions {
            rotation_model_error,
            fixed_axis: self.fixed_axis,
            extra_light,
            vision_augmentation: !self.no_vision_augmentation,
            free_space_alignment: !self.no_free_space_alignment,
            plane_servo: !self.no_plane_servo,
            plane_spiral: !self.no_spiral,
            plane_hold: !self.no_plane_hold,
            perturb_fixtures: !self.fixed_fixtures,
            approach_speed_m_s: self.approach_speed,
            sensor: self.sensor,
            ..Default::default()
        })
    }
}

impl Default for TrialFlags {
    fn default() -> Self {
        TrialFlags {
            fixed_fixtures: false,
            approach_speed: None,
            sensor: Sensor::Wrist,
            fixture_range: Vec::new(),
            light: "default".into(),
            no_vision_augmentation: false,
            no_free_space_alignment: false,
            no_plane_servo: false,
            no_spiral: false,
            no_plane_hold: false,
            rotation_model_error: Vec::new(),
            fixed_axis: false,
        }
    }
}

impl TrialFlags {
    /// The flags that differ from the defaults, as the command line writes them
    /// (`["--light", "extra", "--no-vision-augmentation"]`).
    pub fn words(&self) -> Vec<String> {
        let (Ok(serde_json::Value::Object(mine)), Ok(serde_json::Value::Object(plain))) = (
            serde_json::to_value(self),
            serde_json::to_value(TrialFlags::default()),
        ) else {
            return Vec::new();
        };
        let mut words = Vec::new();
        for (k, v) in &mine {
            if plain.get(k) == Some(v) {
                continue;
            }
            let flag = format!("--{}", k.replace('_', "-"));
            match v {
                serde_json::Value::Bool(true) => words.push(flag),
                serde_json::Value::Bool(false) | serde_json::Value::Null => {}
                serde_json::Value::String(s) => words.extend([flag, s.clone()]),
                serde_json::Value::Array(a) => words.extend([
                    flag,
                    a.iter()
                        .map(|x| x.to_string())
                        .collect::<Vec<_>>()
                        .join(","),
                ]),
                other => words.extend([flag, other.to_string()]),
            }
        }
        words
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_read_from_a_suite_file_say_themselves_as_the_command_line_does() {
        let f: TrialFlags = toml::from_str(
            "fixture_range = [0.03, 15.0]\nlight = \"extra\"\nno_plane_servo = true",
        )
        .expect("parses");
        assert_eq!(
            f.words(),
            [
                "--fixture-range",
                "0.03,15.0",
                "--light",
                "extra",
                "--no-plane-servo"
            ]
        );
        assert!(TrialFlags::default().words().is_empty());
        let e = toml::from_str::<TrialFlags>("no_servo = true").expect_err("unknown");
        assert!(e.to_string().contains("no_servo"), "{e}");
    }

    #[test]
    fn the_rotation_model_error_is_read_checked_and_said() {
        let f: TrialFlags = toml::from_str("rotation_model_error = [20.0, 0.1]\nfixed_axis = true")
            .expect("parses");
        let o = f.options().expect("valid");
        assert_eq!(o.rotation_model_error, Some([20.0, 0.1]));
        assert!(o.fixed_axis);
        assert_eq!(
            f.words(),
            ["--fixed-axis", "--rotation-model-error", "20.0,0.1"]
        );
        assert_eq!(
            TrialFlags::default()
                .options()
                .unwrap()
                .rotation_model_error,
            None
        );
        for (bad, names) in [
            (vec![50.0, 0.1], "TILT_DEG"),
            (vec![20.0, -0.1], "OFFSET_M"),
            (vec![20.0], "give TILT_DEG,OFFSET_M"),
            (vec![f64::NAN, 0.1], "TILT_DEG"),
        ] {
            let f = TrialFlags {
                rotation_model_error: bad.clone(),
                ..TrialFlags::default()
            };
            let e = f.options().expect_err("refused").to_string();
            assert!(e.contains(names), "{bad:?}: {e}");
        }
    }
}
