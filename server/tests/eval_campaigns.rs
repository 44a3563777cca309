//! Campaigns beyond one process: `studio eval --shard K/N` runs a deterministic slice of the
//! plan (the shards disjoint, their union the plan), `studio eval merge` gives the report the
//! unsharded run gives and refuses files that are not one campaign's; a suite runs its cells
//! with their policies (corrected ones made on the way) and the paper's figures beside, and
//! shards the same way; the Kubernetes Indexed Job and the Slurm array run the shard of their
//! index.

mod common;

use std::path::{Path, PathBuf};

use common::studio;

/// Teaches `task` from its scripted demonstration into `dir/<task>.json`.
fn taught(task: &str, dir: &Path) -> PathBuf {
    let out = dir.join(format!("{task}.json"));
    common::teach(task, &out);
    out
}

/// Runs `studio` with `args`: (success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let out = studio().args(args).output().expect("studio runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(args: &[&str]) -> String {
    let (success, stdout, stderr) = run(args);
    assert!(success, "studio {args:?}: {stderr}");
    stdout
}

/// `studio` with `args` fails, says `says` on stderr and prints nothing on stdout.
fn refused(args: &[&str], says: &str) {
    let (success, stdout, stderr) = run(args);
    assert!(!success, "studio {args:?} succeeded: {stdout}");
    assert!(
        stderr.contains(says),
        "studio {args:?}: wanted {says:?} in {stderr}"
    );
    assert!(stdout.is_empty(), "studio {args:?} printed {stdout}");
}

/// A shard file's lines: the header, then (plan index, outcome) per trial, then whether it
/// ended with its end line.
fn shard_lines(path: &Path) -> (serde_json::Value, Vec<(u64, serde_json::Value)>, bool) {
    let text = std::fs::read_to_string(path).expect("the shard file");
    let mut lines = text.lines();
    let header: serde_json::Value =
        serde_json::from_str(lines.next().expect("a header")).expect("JSON");
    let mut trials = Vec::new();
    let mut ended = false;
    for l in lines {
        let v: serde_json::Value = serde_json::from_str(l).expect("JSON");
        if v.get("end").is_some() {
            ended = true;
        } else {
            trials.push((
                v["plan_index"].as_u64().expect("index"),
                v["outcome"].clone(),
            ));
        }
    }
    (header, trials, ended)
}

/// A report without its timing (the only part that differs between runs of the same plan).
fn untimed(mut report: serde_json::Value) -> serde_json::Value {
    let o = report.as_object_mut().expect("an object");
    assert!(o.remove("wall_secs").is_some(), "a report: {o:?}");
    for k in ["trials_per_minute", "real_time_factor", "jobs"] {
        o.remove(k);
    }
    report
}

fn p(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 path")
}

#[test]
fn shards_of_an_evaluation_cover_its_plan_once_and_merge_into_its_report() {
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = taught("drawer", dir.path());
    let plan = [
        "eval",
        "--task",
        "drawer",
        "--variants",
        "silver,black",
        "--trials",
        "2",
        "--fixed-fixtures",
        "--policy",
        p(&policy),
    ];
    let whole: serde_json::Value =
        serde_json::from_str(&ok(&[&plan[..], &["--json", "--jobs", "2"]].concat())).expect("JSON");
    let shard = |k: usize, n: usize| dir.path().join(format!("shard-{k}-of-{n}.jsonl"));
    for k in 0..3 {
        let out = shard(k, 3);
        let (success, stdout, stderr) = run(&[
            &plan[..],
            &[
                "--shard",
                &format!("{k}/3"),
                "--out",
                p(&out),
                "--jobs",
                "1",
            ],
        ]
        .concat());
        assert!(success, "{stderr}");
        assert!(stdout.is_empty(), "a shard prints no report: {stdout}");
        assert!(stderr.contains(&format!("shard {k}/3: ")), "{stderr}");
        let partial = format!("shard-{k}-of-3.jsonl.partial");
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .expect("lists")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&partial))
            .collect();
        assert!(left.is_empty(), "a partial file is left: {left:?}");
    }

    // Disjoint, the plan's four trials between them, each where `i mod 3` puts it.
    let mut seen = Vec::new();
    for k in 0..3 {
        let (header, trials, ended) = shard_lines(&shard(k, 3));
        assert!(ended, "shard {k} ended");
        assert_eq!(header["format"], "ec-studio/eval-shard/1");
        assert_eq!(header["shard"], serde_json::json!({"index": k, "count": 3}));
        for (i, o) in &trials {
            assert_eq!(*i as usize % 3, k, "trial {i} in shard {k}");
            let (variant, seed) = (["silver", "black"][*i as usize / 2], 1000 + i % 2);
            assert_eq!(
                (o["variant"].as_str(), o["seed"].as_u64()),
                (Some(variant), Some(seed))
            );
            seen.push(*i);
        }
    }
    seen.sort_unstable();
    assert_eq!(seen, [0, 1, 2, 3]);

    // Merged, the report the whole run printed.
    let files: Vec<String> = (0..3).map(|k| p(&shard(k, 3)).to_string()).collect();
    let f: Vec<&str> = files.iter().map(String::as_str).collect();
    let merged: serde_json::Value = serde_json::from_str(&ok(&[
        &["eval", "merge"][..],
        &[f[2], f[0], f[1], "--json"],
    ]
    .concat()))
    .expect("JSON");
    assert_eq!(merged["results"].as_array().map(Vec::len), Some(2));
    assert_eq!(untimed(merged), untimed(whole.clone()));
    let table = ok(&["eval", "merge", f[0], f[1], f[2]]);
    assert!(
        table.contains("silver") && table.contains("black"),
        "{table}"
    );

    // What is not one campaign's, refused by name; nothing printed.
    refused(
        &["eval", "merge", f[0], f[1]],
        "shard 2/3 of the plan missing",
    );
    refused(
        &["eval", "merge", f[0], f[0], f[1], f[2]],
        "both are shard 0/3",
    );
    let other = dir.path().join("other-1-of-3.jsonl");
    ok(&[
        &plan[..6],
        &["1", "--fixed-fixtures", "--policy", p(&policy)],
        &["--shard", "1/3", "--out", p(&other)],
    ]
    .concat());
    refused(
        &["eval", "merge", f[0], p(&other), f[2]],
        "is a shard of another plan than",
    );
    refused(
        &["eval", "merge", f[0], p(&other), f[2]],
        "trials: 1 against 2",
    );
    let edit = |name: &str, from: &str, change: &dyn Fn(&str) -> String| {
        let to = dir.path().join(name);
        std::fs::write(&to, change(&std::fs::read_to_string(from).expect("reads"))).expect("w");
        to
    };
    let version = whole["provenance"]["code_version"]
        .as_str()
        .expect("a code version")
        .to_string();
    let older = edit("older.jsonl", f[1], &|t| {
        t.replacen(
            &format!("\"code_version\":\"{version}\""),
            "\"code_version\":\"0ld0ld0\"",
            1,
        )
    });
    refused(
        &["eval", "merge", f[0], p(&older), f[2]],
        "ran code 0ld0ld0",
    );
    let cut = edit("cut.jsonl", f[0], &|t| {
        let lines: Vec<&str> = t.lines().collect();
        lines[..lines.len() - 1].join("\n") + "\n"
    });
    refused(
        &["eval", "merge", p(&cut), f[1], f[2]],
        "stopped before its end",
    );
    let report = dir.path().join("report.json");
    std::fs::write(&report, serde_json::to_string(&whole).expect("JSON")).expect("writes");
    refused(&["eval", "merge", p(&report), f[1], f[2]], "not a shard");

    // A shard's file that is already whole is not run again (a retried pod); another plan's
    // file there is refused; neither is touched.
    let before = std::fs::read_to_string(f[0]).expect("reads");
    let (success, stdout, stderr) = run(&[&plan[..], &["--shard", "0/3", "--out", f[0]]].concat());
    assert!(success && stdout.is_empty(), "{stderr}");
    assert!(
        stderr.contains("is already whole (2 trials); nothing run again"),
        "{stderr}"
    );
    refused(
        &[
            &plan[..6],
            &["1", "--fixed-fixtures", "--policy", p(&policy)],
            &["--shard", "0/3", "--out", f[0]],
        ]
        .concat(),
        "exists: shard 0/3 of another plan or code",
    );
    assert_eq!(std::fs::read_to_string(f[0]).expect("reads"), before);
    refused(
        &[&plan[..], &["--shard", "0/3", "--json"]].concat(),
        "--json: a shard writes JSON Lines",
    );
    // A header that is not a shard, a trial line that is not the plan's: refused by name.
    let zero = edit("zero.jsonl", f[1], &|t| {
        t.replacen(
            "\"shard\":{\"index\":1,\"count\":3}",
            "\"shard\":{\"index\":1,\"count\":0}",
            1,
        )
    });
    refused(
        &["eval", "merge", f[0], p(&zero), f[2]],
        "shard 1/0 is not one",
    );
    let relabelled = edit("relabelled.jsonl", f[1], &|t| {
        t.replacen("\"seed\":1001", "\"seed\":1007", 1)
    });
    refused(
        &["eval", "merge", f[0], p(&relabelled), f[2]],
        "trial 1 is silver seed 1001 (ec) in the plan, not silver seed 1007 (ec)",
    );
    let unwritten = dir.path().join("never.jsonl");
    for (bad, says) in [
        ("0/0", "N must be at least 1"),
        ("3/2", "K must be below N"),
    ] {
        refused(
            &[&plan[..], &["--shard", bad, "--out", p(&unwritten)]].concat(),
            says,
        );
        assert!(!unwritten.exists());
    }
}

/// A small suite: the drawer's taught policy on two handles, and the long handle's regrasp.
const SMALL_SUITE: &str = r#"
name = "small"
description = "the drawers' policy, and the long handle regrasped"

[[policies]]
name = "regrasped"
task = "drawer"
from = "taught"
correct = { variant = "long", seed = 7, correction = "regrasp" }

[[cells]]
table = "t1"
task = "drawer"
variants = ["silver", "long"]
options = { fixed_fixtures = true }
paper.silver = "10/10"
paper.long = "10/10"

[[cells]]
name = "long-regrasped"
table = "t1"
task = "drawer"
variants = ["long"]
policy = "regrasped"
options = { fixed_fixtures = true }
paper.long = { unlatched = "9/10", opened = "9/10" }

[[not_built]]
table = "t2"
task = "a coffee machine"
paper = "10/10"
reason = "no scene yet"
"#;

#[test]
fn a_suite_runs_its_cells_with_the_paper_beside_and_merges_from_shards() {
    let dir = tempfile::tempdir().expect("temp dir");
    let suite = dir.path().join("small.toml");
    std::fs::write(&suite, SMALL_SUITE).expect("writes");
    let s = p(&suite);
    let record = dir.path().join("rec");
    let whole: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "--suite",
        s,
        "--trials",
        "1",
        "--json",
        "--record",
        p(&record),
    ]))
    .expect("JSON");
    let cells = whole["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 2);
    let row = |c: usize, v: &str| {
        cells[c]["results"]
            .as_array()
            .and_then(|r| r.iter().find(|r| r["variant"] == v))
            .unwrap_or_else(|| panic!("cell {c} {v}"))
            .clone()
    };
    assert_eq!(row(0, "silver")["successes"], 1);
    assert_eq!(
        row(0, "long")["successes"],
        0,
        "the taught grasp closes on nothing"
    );
    assert_eq!(row(1, "long")["successes"], 1, "regrasped");
    assert_eq!(
        cells[1]["cell"]["corrections"],
        serde_json::json!(["regrasp (long seed 7)"])
    );
    let short = whole["short_of_the_paper"].as_array().expect("a list");
    assert_eq!(short.len(), 1, "{short:?}");
    assert!(
        short[0].as_str().is_some_and(|s| s.contains("long")),
        "{short:?}"
    );
    assert_eq!(whole["not_built"][0]["task"], "a coffee machine");
    for (c, v) in [("table-t1-drawer-ec", "silver"), ("long-regrasped", "long")] {
        let mcap = record.join(c).join(format!("{v}-seed1000.mcap"));
        assert!(mcap.is_file(), "{} recorded", mcap.display());
    }

    // Two shards merged: the same report; the Markdown with the paper beside.
    let shard = |k: usize| dir.path().join(format!("s{k}.jsonl"));
    for k in 0..2 {
        ok(&[
            "eval",
            "--suite",
            s,
            "--trials",
            "1",
            "--shard",
            &format!("{k}/2"),
            "--out",
            p(&shard(k)),
        ]);
    }
    let merged: serde_json::Value = serde_json::from_str(&ok(&[
        "eval",
        "merge",
        p(&shard(1)),
        p(&shard(0)),
        "--json",
    ]))
    .expect("JSON");
    assert_eq!(untimed(merged), untimed(whole));
    let md = ok(&["eval", "merge", p(&shard(0)), p(&shard(1))]);
    for line in [
        "| t1 | drawer | silver | ec | taught from the task's scripted demonstration | \
         `--fixed-fixtures` | 1/1 | 10/10 | ≥ 1 ✓ |",
        "| t1 | drawer | long | ec | taught from the task's scripted demonstration + regrasp \
         (long seed 7) | `--fixed-fixtures` | unlatched 1/1, opened 1/1 | unlatched 9/10, \
         opened 9/10 | ≥ 1, ≥ 1 ✓ |",
        "**short**",
        "| t2 | a coffee machine | 10/10 | no scene yet |",
    ] {
        assert!(md.contains(line), "wanted {line:?} in\n{md}");
    }
}

#[test]
fn suite_files_are_checked_before_anything_is_taught() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cases: [(&str, &str, &str); 7] = [
        (
            "variants = [\"silver\", \"long\"]",
            "variants = [\"gold\"]",
            "gold",
        ),
        (
            "paper.silver = \"10/10\"",
            "paper.black = \"10/10\"",
            "'black' is not one of the cell's variants",
        ),
        (
            "unlatched = \"9/10\"",
            "closed = \"9/10\"",
            "'closed' is not one of the variant's success stages",
        ),
        (
            "policy = \"regrasped\"",
            "policy = \"regrasp\"",
            "no policy 'regrasp' in the suite",
        ),
        (
            "from = \"taught\"",
            "from = \"learnt\"",
            "'learnt' is not a policy named above it",
        ),
        (
            "correction = \"regrasp\"",
            "correction = \"wiggle\"",
            "no scripted correction 'wiggle'",
        ),
        (
            "fixed_fixtures = true }\npaper.silver",
            "fixed_fixture = true }\npaper.silver",
            "unknown field `fixed_fixture`",
        ),
    ];
    for (from, to, says) in cases {
        assert!(SMALL_SUITE.contains(from), "{from}");
        let f = dir.path().join("bad.toml");
        std::fs::write(&f, SMALL_SUITE.replacen(from, to, 1)).expect("writes");
        let (success, stdout, stderr) = run(&["eval", "--suite", p(&f), "--trials", "1"]);
        assert!(!success && stdout.is_empty(), "{to}: {stdout}");
        assert!(stderr.contains(says), "{to}: wanted {says:?} in {stderr}");
        assert!(
            !stderr.contains("making "),
            "{to}: checked before making: {stderr}"
        );
    }
    refused(&["eval", "--suite", "tables"], "known: paper");
    refused(
        &["eval", "--suite", "paper", "--no-spiral"],
        "its cells give their own",
    );
    refused(
        &["eval", "--suite", "paper", "--task", "drawer"],
        "cannot be used with",
    );
}

/// The `- name:`/`value:` pairs of a manifest's `env:` list.
fn manifest_env(yaml: &str) -> Vec<(String, String)> {
    let lines: Vec<&str> = yaml.lines().map(str::trim).collect();
    lines
        .windows(2)
        .filter_map(|w| {
            let name = w[0].strip_prefix("- name: ")?;
            let value = w[1].strip_prefix("value: ")?;
            Some((name.to_string(), value.trim_matches('"').to_string()))
        })
        .collect()
}

/// A manifest field's value (`completions: 4`).
fn field<'a>(yaml: &'a str, key: &str) -> &'a str {
    yaml.lines()
        .find_map(|l| l.trim().strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("no {key} in the manifest"))
}

/// Checks that `file` is the shard `k` of `n` of a drawer plan with one trial: plan index `k`.
fn one_trial_shard(file: &Path, k: u64, n: u64) {
    let (header, trials, ended) = shard_lines(file);
    assert!(ended);
    assert_eq!(header["shard"], serde_json::json!({"index": k, "count": n}));
    assert_eq!(trials.len(), 1);
    assert_eq!(trials[0].0, k);
    assert_eq!(trials[0].1["seed"], 1000 + k);
}

#[test]
fn the_kubernetes_job_and_the_slurm_array_run_the_shard_of_their_index() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let dir = tempfile::tempdir().expect("temp dir");
    let policy = taught("drawer", dir.path());
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).expect("mkdir");
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_studio"), bin.join("studio")).expect("ln");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );

    // The Indexed Job: its container's command, as the pod of index 1 runs it.
    let yaml = std::fs::read_to_string(root.join("server/deploy/eval-indexed-job.yaml"))
        .expect("the manifest");
    assert_eq!(field(&yaml, "completionMode"), "Indexed");
    let n: u64 = field(&yaml, "completions").parse().expect("a count");
    let env = manifest_env(&yaml);
    let get = |k: &str| {
        env.iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("no {k} in env"))
    };
    assert_eq!(
        get("SHARDS"),
        n.to_string(),
        "SHARDS is the Job's completions"
    );
    assert_eq!(get("EVAL_ARGS"), "--suite paper --trials 20");
    let lines: Vec<&str> = yaml.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.trim() == "args:")
        .expect("args");
    let script = lines[at + 1].trim().strip_prefix("- ").expect("one arg");
    assert_eq!(field(&yaml, "command"), r#"["/bin/sh", "-c"]"#);
    // One trial: the plan of n trials has one in each shard.
    let eval_args = format!(
        "--task drawer --variants silver --trials {n} --fixed-fixtures --policy {}",
        policy.display()
    );
    let k8s = dir.path().join("k8s");
    std::fs::create_dir(&k8s).expect("mkdir");
    let ran = std::process::Command::new("/bin/sh")
        .args(["-c", script])
        .current_dir(root)
        .env("PATH", &path)
        .env("JOB_COMPLETION_INDEX", "1")
        .env("SHARDS", n.to_string())
        .env("EVAL_ARGS", &eval_args)
        .env("RESULTS", &k8s)
        .output()
        .expect("sh runs");
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    one_trial_shard(&k8s.join(format!("shard-1-of-{n}.jsonl")), 1, n);

    // The Slurm array: task 2 of its --array.
    let sbatch = root.join("server/deploy/eval-array.sbatch");
    let text = std::fs::read_to_string(&sbatch).expect("the script");
    let array = text
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .expect("an --array");
    let (lo, hi) = array.split_once('-').expect("0-N");
    let (lo, hi): (u64, u64) = (lo.parse().expect("lo"), hi.parse().expect("hi"));
    let count = hi - lo + 1;
    assert_eq!(count, n, "as many shards as the Job's");
    let slurm = dir.path().join("slurm");
    let ran = std::process::Command::new("bash")
        .arg(&sbatch)
        .current_dir(root)
        .env("STUDIO", env!("CARGO_BIN_EXE_studio"))
        .env("SLURM_ARRAY_TASK_ID", (lo + 2).to_string())
        .env("SLURM_ARRAY_TASK_MIN", lo.to_string())
        .env("SLURM_ARRAY_TASK_MAX", hi.to_string())
        .env("SLURM_ARRAY_TASK_COUNT", count.to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("EVAL_ARGS", &eval_args)
        .env("RESULTS", &slurm)
        .output()
        .expect("bash runs");
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    one_trial_shard(&slurm.join(format!("shard-2-of-{n}.jsonl")), 2, n);
    let not_an_array = std::process::Command::new("bash")
        .arg(&sbatch)
        .current_dir(root)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .expect("bash runs");
    assert!(!not_an_array.status.success());
    assert!(
        String::from_utf8_lossy(&not_an_array.stderr).contains("run it as an array job"),
        "{}",
        String::from_utf8_lossy(&not_an_array.stderr)
    );
}
