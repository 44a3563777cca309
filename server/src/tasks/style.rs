//! How a scripted demonstration is given: a person's style, drawn per seed from ranges.
//!
//! A task's program (`[demo] steps`) says what the person does; the style says how: how long
//! they rest between steps (often not at all), how fast they move, how they come up to speed
//! (a minimum-jerk ramp), whether they hesitate on the way, whether a free move overshoots a
//! little and comes back, and how much their hand trembles. `scripted` plays the program as
//! written; `natural` and `hurried` are people. A task file may give its own ranges
//! (`[demo.style]`), and `studio demo --style` names a preset and overrides ranges:
//! `--style natural,speed_scale=2..2.5,rest_secs=0`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A closed range `[lo, hi]` a style parameter is drawn from (uniformly); one number is a
/// range of one value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(from = "SpanRepr", into = "SpanRepr")]
pub struct Span {
    pub lo: f64,
    pub hi: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum SpanRepr {
    One(f64),
    Two([f64; 2]),
}

impl From<SpanRepr> for Span {
    fn from(r: SpanRepr) -> Self {
        match r {
            SpanRepr::One(v) => Span { lo: v, hi: v },
            SpanRepr::Two([lo, hi]) => Span { lo, hi },
        }
    }
}

impl From<Span> for SpanRepr {
    fn from(s: Span) -> Self {
        if s.lo == s.hi {
            SpanRepr::One(s.lo)
        } else {
            SpanRepr::Two([s.lo, s.hi])
        }
    }
}

impl Span {
    /// The range of the one value `v`.
    pub const fn at(v: f64) -> Span {
        Span { lo: v, hi: v }
    }

    /// The range `[lo, hi]`.
    pub const fn new(lo: f64, hi: f64) -> Span {
        Span { lo, hi }
    }

    fn draw(&self, rng: &mut ChaCha8Rng) -> f64 {
        if self.hi > self.lo {
            rng.random_range(self.lo..=self.hi)
        } else {
            self.lo
        }
    }

    fn check(&self, name: &str, min: f64, max: f64) -> Result<(), String> {
        let (lo, hi) = (self.lo, self.hi);
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(format!("style.{name}: {lo}..{hi} must be finite numbers"));
        }
        if lo > hi {
            return Err(format!(
                "style.{name}: {lo}..{hi} is empty (the low end is above the high end)"
            ));
        }
        if lo < min || hi > max {
            return Err(format!(
                "style.{name}: {lo}..{hi} is outside [{min}, {max}]"
            ));
        }
        Ok(())
    }
}

impl std::fmt::Display for Span {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.lo == self.hi {
            write!(f, "{}", self.lo)
        } else {
            write!(f, "{}..{}", self.lo, self.hi)
        }
    }
}

/// The ranges a demonstration style is drawn from. Missing fields in a task file take the
/// `scripted` values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StyleRanges {
    /// How long the person rests at each `wait` of the program after the first, s; none keeps
    /// the program's waits. 0 is no rest at all (a slide runs straight into the drop).
    pub rest_secs: Option<Span>,
    /// Factor on every speed of the program (moves, pushes, turns).
    pub speed_scale: Span,
    /// Time to come up to speed at the start of a motion (a minimum-jerk ramp), s.
    pub ramp_secs: Span,
    /// Chance that a motion step has a hesitation, in [0, 1].
    pub hesitation_chance: f64,
    /// How long a hesitation lasts, s: the hand slows to a tenth of its speed and goes on.
    pub hesitation_secs: Span,
    /// How far a free move goes past its end before coming back, m.
    pub overshoot_m: Span,
    /// Hand tremor, m (the random walk's σ); none keeps the task's `jitter_m`.
    pub tremor_m: Option<Span>,
}

impl Default for StyleRanges {
    fn default() -> Self {
        StyleRanges::SCRIPTED
    }
}

/// The presets `--style` names.
pub const STYLE_PRESETS: [&str; 3] = ["scripted", "natural", "hurried"];

impl StyleRanges {
    /// The program as written: its waits, its speeds, no ramps, hesitations or overshoots.
    pub const SCRIPTED: StyleRanges = StyleRanges {
        rest_secs: None,
        speed_scale: Span::at(1.0),
        ramp_secs: Span::at(0.0),
        hesitation_chance: 0.0,
        hesitation_secs: Span::at(0.0),
        overshoot_m: Span::at(0.0),
        tremor_m: None,
    };

    /// A person at their own pace: short rests or none, pushes at 2.4–3.6 cm/s where the
    /// program says 2, turns at 36–54°/s, ramps, an occasional hesitation, small overshoots.
    pub const NATURAL: StyleRanges = StyleRanges {
        rest_secs: Some(Span::new(0.0, 0.2)),
        speed_scale: Span::new(1.2, 1.8),
        ramp_secs: Span::new(0.15, 0.4),
        hesitation_chance: 0.3,
        hesitation_secs: Span::new(0.1, 0.3),
        overshoot_m: Span::new(0.0, 0.003),
        tremor_m: Some(Span::new(0.0002, 0.0005)),
    };

    /// A person in a hurry: almost no rests, 1.5–1.75 times the program's speeds, short ramps,
    /// larger overshoots. (From about 1.8 times on, the drawer's pull comes so hard that the
    /// bolt jams against the catch before the handle has cleared it, and the drawer stays shut:
    /// `studio demo --task drawer --style hurried,speed_scale=1.95` shows it.)
    pub const HURRIED: StyleRanges = StyleRanges {
        rest_secs: Some(Span::new(0.0, 0.05)),
        speed_scale: Span::new(1.5, 1.75),
        ramp_secs: Span::new(0.05, 0.15),
        hesitation_chance: 0.1,
        hesitation_secs: Span::new(0.05, 0.15),
        overshoot_m: Span::new(0.001, 0.006),
        tremor_m: Some(Span::new(0.0003, 0.0008)),
    };

    /// The preset named `name`.
    pub fn preset(name: &str) -> Option<StyleRanges> {
        match name {
            "scripted" => Some(StyleRanges::SCRIPTED),
            "natural" => Some(StyleRanges::NATURAL),
            "hurried" => Some(StyleRanges::HURRIED),
            _ => None,
        }
    }

    /// The name of the preset these ranges are, if they are one.
    pub fn preset_name(&self) -> Option<&'static str> {
        STYLE_PRESETS
            .iter()
            .copied()
            .find(|name| StyleRanges::preset(name).as_ref() == Some(self))
    }

    /// Parses `--style`: a preset, then `name=lo..hi` (or `name=v`) overrides, comma
    /// separated; with no preset first, the overrides apply to `base`.
    pub fn parse(text: &str, base: &StyleRanges) -> Result<StyleRanges, String> {
        let mut r = *base;
        for (i, item) in text.split(',').map(str::trim).enumerate() {
            if item.is_empty() {
                return Err(format!("--style: empty item in '{text}'"));
            }
            let Some((name, value)) = item.split_once('=') else {
                if i > 0 {
                    return Err(format!(
                        "--style: '{item}' is not name=range (a preset comes first)"
                    ));
                }
                r = StyleRanges::preset(item).ok_or_else(|| {
                    format!(
                        "--style: no preset '{item}' (presets: {})",
                        STYLE_PRESETS.join(", ")
                    )
                })?;
                continue;
            };
            let span =
                parse_span(value.trim()).map_err(|e| format!("--style: {}: {e}", name.trim()))?;
            match name.trim() {
                "rest_secs" => r.rest_secs = Some(span),
                "speed_scale" => r.speed_scale = span,
                "ramp_secs" => r.ramp_secs = span,
                "hesitation_chance" if span.lo == span.hi => r.hesitation_chance = span.lo,
                "hesitation_chance" => {
                    return Err("--style: hesitation_chance is one number in [0, 1]".into());
                }
                "hesitation_secs" => r.hesitation_secs = span,
                "overshoot_m" => r.overshoot_m = span,
                "tremor_m" => r.tremor_m = Some(span),
                other => {
                    return Err(format!(
                        "--style: no style parameter '{other}' (rest_secs, speed_scale, \
                         ramp_secs, hesitation_chance, hesitation_secs, overshoot_m, tremor_m)"
                    ));
                }
            }
        }
        r.validate()?;
        Ok(r)
    }

    /// Refuses an empty, negative or implausible range, naming it.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(s) = self.rest_secs {
            s.check("rest_secs", 0.0, 5.0)?;
        }
        self.speed_scale.check("speed_scale", 0.25, 4.0)?;
        if self.speed_scale.lo <= 0.0 {
            return Err("style.speed_scale must be above 0".into());
        }
        self.ramp_secs.check("ramp_secs", 0.0, 2.0)?;
        Span::at(self.hesitation_chance).check("hesitation_chance", 0.0, 1.0)?;
        self.hesitation_secs.check("hesitation_secs", 0.0, 2.0)?;
        self.overshoot_m.check("overshoot_m", 0.0, 0.02)?;
        if let Some(s) = self.tremor_m {
            s.check("tremor_m", 0.0, 0.003)?;
        }
        Ok(())
    }

    /// The style of the demonstration seeded by `seed`.
    pub fn draw(&self, seed: u64) -> Style {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x571e_5eed);
        Style {
            ranges: *self,
            speed_scale: self.speed_scale.draw(&mut rng),
            ramp_secs: self.ramp_secs.draw(&mut rng),
            tremor_m: self.tremor_m.map(|s| s.draw(&mut rng)),
            rng,
        }
    }
}

/// Parses `lo..hi` or one number into a [`Span`].
pub fn parse_span(v: &str) -> Result<Span, String> {
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{s}' is not a number"))
    };
    match v.split_once("..") {
        Some((lo, hi)) => Ok(Span::new(num(lo)?, num(hi)?)),
        None => Ok(Span::at(num(v)?)),
    }
}

impl std::fmt::Display for StyleRanges {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(name) = self.preset_name() {
            return write!(f, "{name}");
        }
        let opt = |s: Option<Span>| s.map_or("as written".to_string(), |s| s.to_string());
        write!(
            f,
            "rest_secs={},speed_scale={},ramp_secs={},hesitation_chance={},hesitation_secs={},\
             overshoot_m={},tremor_m={}",
            opt(self.rest_secs),
            self.speed_scale,
            self.ramp_secs,
            self.hesitation_chance,
            self.hesitation_secs,
            self.overshoot_m,
            opt(self.tremor_m)
        )
    }
}

/// One demonstration's style: the per-demonstration draws, and the generator of the per-step
/// ones (rests, hesitations, overshoots) in program order.
#[derive(Debug, Clone)]
pub struct Style {
    ranges: StyleRanges,
    /// Factor on every speed.
    pub speed_scale: f64,
    /// Ramp up to speed at the start of each motion, s.
    pub ramp_secs: f64,
    /// Tremor σ, m, or the task's.
    pub tremor_m: Option<f64>,
    rng: ChaCha8Rng,
}

/// A hesitation drawn for a step: when it starts (s of the step's own time) and how long.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hesitation {
    pub at_secs: f64,
    pub secs: f64,
}

impl Style {
    /// The rest at a `wait` of `written_secs` (the program's value when rests are as written).
    pub fn rest(&mut self, written_secs: f64) -> f64 {
        match self.ranges.rest_secs {
            Some(s) => s.draw(&mut self.rng),
            None => written_secs,
        }
    }

    /// A hesitation for a motion step expected to last `secs`, or none.
    pub fn hesitation(&mut self, secs: f64) -> Option<Hesitation> {
        let c = self.ranges.hesitation_chance;
        if c <= 0.0 || self.rng.random::<f64>() >= c {
            return None;
        }
        let at = self.rng.random_range(0.2..=0.8) * secs.max(0.0);
        Some(Hesitation {
            at_secs: at,
            secs: self.ranges.hesitation_secs.draw(&mut self.rng),
        })
    }

    /// The overshoot of a free move, m.
    pub fn overshoot(&mut self) -> f64 {
        self.ranges.overshoot_m.draw(&mut self.rng)
    }

    /// The ranges it was drawn from.
    pub fn ranges(&self) -> &StyleRanges {
        &self.ranges
    }

    /// The per-demonstration draws, in words (for a recording's metadata).
    pub fn describe(&self) -> String {
        format!(
            "{} (speed ×{:.2}, ramp {:.2} s{})",
            self.ranges,
            self.speed_scale,
            self.ramp_secs,
            self.tremor_m
                .map_or(String::new(), |t| format!(", tremor {:.2} mm", t * 1e3))
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_and_overrides_parse() {
        let base = StyleRanges::SCRIPTED;
        assert_eq!(
            StyleRanges::parse("natural", &base).unwrap(),
            StyleRanges::NATURAL
        );
        let r = StyleRanges::parse("hurried,speed_scale=1.5..2,rest_secs=0", &base).unwrap();
        assert_eq!(r.speed_scale, Span::new(1.5, 2.0));
        assert_eq!(r.rest_secs, Some(Span::at(0.0)));
        assert_eq!(r.ramp_secs, StyleRanges::HURRIED.ramp_secs);
        let r = StyleRanges::parse("overshoot_m=0.002", &base).unwrap();
        assert_eq!(r.overshoot_m, Span::at(0.002));
        assert_eq!(r.speed_scale, Span::at(1.0));
    }

    #[test]
    fn bad_ranges_are_refused_by_name() {
        let base = StyleRanges::SCRIPTED;
        for (text, names) in [
            ("speed_scale=2..1", "speed_scale"),
            ("rest_secs=-0.1..0.2", "rest_secs"),
            ("tremor_m=0..1", "tremor_m"),
            ("natural,ramp_secs=x", "ramp_secs"),
            ("speed_scale=0", "speed_scale"),
            ("lazy", "no preset 'lazy'"),
            ("hesitation_chance=1.5", "hesitation_chance"),
            ("wobble=1", "no style parameter 'wobble'"),
            ("speed_scale=1,natural", "preset comes first"),
        ] {
            let e = StyleRanges::parse(text, &base).unwrap_err();
            assert!(e.contains(names), "{text}: {e}");
        }
    }

    #[test]
    fn a_style_repeats_by_seed_and_stays_in_its_ranges() {
        let r = StyleRanges::NATURAL;
        let (mut a, mut b) = (r.draw(5), r.draw(5));
        assert_eq!(a.speed_scale, b.speed_scale);
        assert_eq!(a.rest(0.4), b.rest(0.4));
        for seed in 0..50 {
            let mut s = r.draw(seed);
            assert!((1.2..=1.8).contains(&s.speed_scale));
            assert!((0.0..=0.2).contains(&s.rest(0.4)));
            assert!((0.0..=0.003).contains(&s.overshoot()));
        }
        let mut scripted = StyleRanges::SCRIPTED.draw(3);
        assert_eq!(scripted.rest(0.4), 0.4);
        assert_eq!(scripted.hesitation(2.0), None);
        assert_eq!(scripted.speed_scale, 1.0);
    }
}
