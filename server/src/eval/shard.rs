//! A shard's file, JSON Lines: a header (the code version, the shard, the whole plan and its
//! digest), a line per trial as it ends (its plan index and outcome), and an end line once the
//! shard's last trial has ended — a file without it is a shard that stopped early. Merging
//! checks that the files are one campaign's — same code, same plan, every shard of the count
//! once, each complete with exactly its own trials — and puts the outcomes back in plan order.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::campaign::{PlanSpec, Shard};
use super::report::CODE_VERSION;
use super::trial::TrialOutcome;

/// The first line's `format`: what the file is, and which version of this layout.
pub const SHARD_FORMAT: &str = "ec-studio/eval-shard/1";

/// A shard file's first line.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardHeader {
    pub format: String,
    pub code_version: String,
    pub shard: Shard,
    pub plan_sha256: String,
    pub plan: PlanSpec,
}

/// A trial's line.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct TrialLine {
    plan_index: usize,
    outcome: TrialOutcome,
}

/// The last line.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct EndLine {
    end: ShardEnd,
}

/// How a shard ended: its trials and wall time, and how many ran at once.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ShardEnd {
    pub trials: usize,
    pub wall_secs: f64,
    pub jobs: usize,
}

/// Writes a shard's file as its trials end, each line flushed (what ran is never lost): to
/// `F.partial.<pid>`, synced and renamed to `F` with the end line — so `F` is there only once
/// the shard is whole, and a shard rerun after a crash (a Job's retry) starts afresh. The
/// first write error is kept for [`ShardWriter::finish`]; the trials go on.
pub struct ShardWriter {
    what: String,
    out: Box<dyn Write + Send>,
    rename: Option<(PathBuf, PathBuf)>,
    error: Option<anyhow::Error>,
}

impl std::fmt::Debug for ShardWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShardWriter")
            .field("what", &self.what)
            .finish_non_exhaustive()
    }
}

impl ShardWriter {
    /// A writer to `path` (stdout when None), its header written.
    pub fn create(path: Option<&Path>, shard: Shard, plan: &PlanSpec) -> anyhow::Result<Self> {
        let (what, out, rename): (String, Box<dyn Write + Send>, _) = match path {
            Some(p) => {
                if p.exists() {
                    anyhow::bail!(
                        "--out: {} exists (the shard has run); nothing was run",
                        p.display()
                    );
                }
                // Its own partial file: two processes of one index (a Job may briefly run two
                // pods for one) never write into one file.
                let partial =
                    PathBuf::from(format!("{}.partial.{}", p.display(), std::process::id()));
                let file = std::fs::File::create(&partial)
                    .map_err(|e| anyhow::anyhow!("--out {}: {e}", partial.display()))?;
                (
                    format!("--out {}", partial.display()),
                    Box::new(std::io::BufWriter::new(file)),
                    Some((partial, p.to_path_buf())),
                )
            }
            None => ("stdout".into(), Box::new(std::io::stdout()), None),
        };
        let mut w = ShardWriter {
            what,
            out,
            rename,
            error: None,
        };
        w.line(&ShardHeader {
            format: SHARD_FORMAT.into(),
            code_version: CODE_VERSION.into(),
            shard,
            plan_sha256: plan.sha256(),
            plan: plan.clone(),
        });
        match w.error.take() {
            Some(e) => Err(e.context(format!("writing {}", w.what))),
            None => Ok(w),
        }
    }

    /// A trial's line.
    pub fn trial(&mut self, plan_index: usize, outcome: &TrialOutcome) {
        self.line(&TrialLine {
            plan_index,
            outcome: outcome.clone(),
        });
    }

    /// The end line; the first error of any write.
    pub fn finish(mut self, end: ShardEnd) -> anyhow::Result<()> {
        self.line(&EndLine { end });
        if let Some(e) = self.error {
            return Err(e.context(format!("writing {}", self.what)));
        }
        if let Some((partial, done)) = &self.rename {
            // On disk before it is published (a shared volume, a node that crashes).
            std::fs::File::open(partial)
                .and_then(|f| f.sync_all())
                .map_err(|e| anyhow::anyhow!("--out: syncing {}: {e}", partial.display()))?;
            std::fs::rename(partial, done).map_err(|e| {
                anyhow::anyhow!(
                    "--out: renaming {} to {}: {e}",
                    partial.display(),
                    done.display()
                )
            })?;
        }
        Ok(())
    }

    fn line(&mut self, value: &impl Serialize) {
        if self.error.is_some() {
            return;
        }
        let written = serde_json::to_string(value)
            .map_err(anyhow::Error::from)
            .and_then(|l| Ok(writeln!(self.out, "{l}").and_then(|_| self.out.flush())?));
        if let Err(e) = written {
            self.error = Some(e);
        }
    }
}

/// One shard file, read and checked against itself.
#[derive(Debug)]
pub struct ShardFile {
    pub path: PathBuf,
    pub header: ShardHeader,
    pub outcomes: Vec<(usize, TrialOutcome)>,
    pub end: ShardEnd,
}

/// Reads a shard file: its header, every trial, the end line; refused naming the file and
/// line where it is not one, or not whole.
pub fn read_shard(path: &Path) -> anyhow::Result<ShardFile> {
    let name = path.display().to_string();
    let file =
        std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{name}: cannot read it: {e}"))?;
    let mut lines = std::io::BufReader::new(file).lines().enumerate();
    let header: ShardHeader = match lines.next() {
        Some((_, Ok(l))) => {
            let v: serde_json::Value = serde_json::from_str(&l).map_err(|e| {
                anyhow::anyhow!("{name}: line 1 is not a shard file's header ({e})")
            })?;
            let format = v.get("format").and_then(|f| f.as_str()).unwrap_or("");
            if format != SHARD_FORMAT {
                anyhow::bail!(
                    "{name}: not a shard of `studio eval --shard` (its first line's format is \
                     '{format}', not '{SHARD_FORMAT}')"
                );
            }
            serde_json::from_value(v)
                .map_err(|e| anyhow::anyhow!("{name}: line 1, the header: {e}"))?
        }
        Some((_, Err(e))) => anyhow::bail!("{name}: {e}"),
        None => anyhow::bail!("{name}: empty, not a shard file"),
    };
    if header.shard.count == 0 || header.shard.index >= header.shard.count {
        anyhow::bail!(
            "{name}: line 1, the header: shard {} is not one (K must be below N, N at least 1)",
            header.shard
        );
    }
    let planned = header.plan.trials();
    let total = planned.len();
    let mut outcomes = Vec::new();
    let mut end = None;
    for (n, line) in lines {
        let line = line.map_err(|e| anyhow::anyhow!("{name}: line {}: {e}", n + 1))?;
        if end.is_some() {
            anyhow::bail!("{name}: line {}: more after the end line", n + 1);
        }
        if let Ok(e) = serde_json::from_str::<EndLine>(&line) {
            end = Some(e.end);
            continue;
        }
        let t: TrialLine = serde_json::from_str(&line)
            .map_err(|e| anyhow::anyhow!("{name}: line {}: not a trial's line ({e})", n + 1))?;
        if t.plan_index >= total || !header.shard.takes(t.plan_index) {
            anyhow::bail!(
                "{name}: line {}: trial {} is not one of shard {}'s (of a plan of {total})",
                n + 1,
                t.plan_index,
                header.shard
            );
        }
        let want = &planned[t.plan_index];
        let cell = &header.plan.cells[want.cell];
        if (t.outcome.variant.as_str(), t.outcome.seed, t.outcome.method)
            != (want.variant, want.seed, cell.method)
        {
            anyhow::bail!(
                "{name}: line {}: trial {} is {} seed {} ({}) in the plan, not {} seed {} ({})",
                n + 1,
                t.plan_index,
                want.variant,
                want.seed,
                cell.method.name(),
                t.outcome.variant,
                t.outcome.seed,
                t.outcome.method.name()
            );
        }
        outcomes.push((t.plan_index, t.outcome));
    }
    let expected = (0..total).filter(|i| header.shard.takes(*i)).count();
    let Some(end) = end else {
        anyhow::bail!(
            "{name}: shard {} stopped before its end: {} of its {expected} trials, no end line",
            header.shard,
            outcomes.len()
        );
    };
    outcomes.sort_by_key(|(i, _)| *i);
    if let Some(w) = outcomes.windows(2).find(|w| w[0].0 == w[1].0) {
        anyhow::bail!("{name}: trial {} is in it twice", w[0].0);
    }
    if outcomes.len() != expected {
        anyhow::bail!(
            "{name}: shard {} has {} of its {expected} trials",
            header.shard,
            outcomes.len()
        );
    }
    Ok(ShardFile {
        path: path.to_path_buf(),
        header,
        outcomes,
        end,
    })
}

/// Shards merged: the plan, every outcome in plan order, the shards' wall time summed (the
/// machine time the campaign took) and their trials at once summed.
#[derive(Debug)]
pub struct Merged {
    pub plan: PlanSpec,
    pub outcomes: Vec<TrialOutcome>,
    pub wall_secs: f64,
    pub jobs: usize,
}

/// Reads and merges shard files: refused, naming what does not match, unless they are every
/// shard of one plan under one code version, each once.
pub fn merge(paths: &[PathBuf]) -> anyhow::Result<Merged> {
    if paths.is_empty() {
        anyhow::bail!("merge: give the shard files (`studio eval … --shard K/N --out F`)");
    }
    let files = paths
        .iter()
        .map(|p| read_shard(p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    for f in &files {
        if f.header.plan_sha256 != f.header.plan.sha256() {
            anyhow::bail!(
                "{}: its plan does not hash to the plan_sha256 its header gives (edited?)",
                f.path.display()
            );
        }
    }
    let first = &files[0];
    let n = first.header.shard.count;
    if first.header.code_version != CODE_VERSION {
        tracing::warn!(
            "the shards ran code {}, this merge is code {}: the report is summed by this code",
            first.header.code_version,
            CODE_VERSION
        );
    }
    for f in &files[1..] {
        let (a, b) = (&first.header, &f.header);
        if b.code_version != a.code_version {
            anyhow::bail!(
                "{}: ran code {}, {} ran code {}: a trial is only the same trial under the same \
                 code",
                f.path.display(),
                b.code_version,
                first.path.display(),
                a.code_version
            );
        }
        if b.plan_sha256 != a.plan_sha256 || b.plan != a.plan {
            anyhow::bail!(
                "{}: is a shard of another plan than {} ({})",
                f.path.display(),
                first.path.display(),
                plan_difference(&a.plan, &b.plan)
            );
        }
        if b.shard.count != n {
            anyhow::bail!(
                "{}: is shard {} — of {} shards, but {} is of {n}",
                f.path.display(),
                b.shard,
                b.shard.count,
                first.path.display()
            );
        }
    }
    let mut seen: Vec<Option<&Path>> = vec![None; n];
    for f in &files {
        let k = f.header.shard.index;
        if let Some(other) = seen[k] {
            anyhow::bail!(
                "{} and {}: both are shard {k}/{n}",
                other.display(),
                f.path.display()
            );
        }
        seen[k] = Some(&f.path);
    }
    let missing: Vec<String> = (0..n)
        .filter(|k| seen[*k].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        anyhow::bail!(
            "merge: shard{} {} of the plan missing: give every shard's file",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", ")
        );
    }
    let mut all: Vec<(usize, TrialOutcome)> = Vec::new();
    let (mut wall_secs, mut jobs) = (0.0, 0);
    let plan = first.header.plan.clone();
    for f in files {
        wall_secs += f.end.wall_secs;
        jobs += f.end.jobs;
        all.extend(f.outcomes);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(Merged {
        plan,
        outcomes: all.into_iter().map(|(_, o)| o).collect(),
        wall_secs,
        jobs,
    })
}

/// The first difference between two plans, in words.
fn plan_difference(a: &PlanSpec, b: &PlanSpec) -> String {
    if a.name != b.name || a.kind != b.kind {
        return format!("'{}' against '{}'", b.name, a.name);
    }
    if a.cells.len() != b.cells.len() {
        return format!("{} cells against {}", b.cells.len(), a.cells.len());
    }
    for (x, y) in a.cells.iter().zip(&b.cells) {
        if x == y {
            continue;
        }
        let (xj, yj) = (
            serde_json::to_value(x).unwrap_or_default(),
            serde_json::to_value(y).unwrap_or_default(),
        );
        let field = match (xj.as_object(), yj.as_object()) {
            (Some(xo), Some(yo)) => xo
                .iter()
                .find(|(k, v)| yo.get(*k) != Some(v))
                .map(|(k, v)| {
                    format!(
                        "{k}: {} against {}",
                        yo.get(k).map(|v| v.to_string()).unwrap_or_default(),
                        v
                    )
                })
                .unwrap_or_default(),
            _ => String::new(),
        };
        return format!("cell '{}' differs: {field}", y.name);
    }
    "the plan differs".into()
}
