//! Recordings written during a run read back with the same number of samples; a file cut short
//! mid-chunk reads back up to its last flush; and the files open in the PyPI `mcap` reader.

use std::path::{Path, PathBuf};
use std::process::Command as Process;

use robot_bridge::{Command, Gains, Robot};
use studio_server::drive::GoalTour;
use studio_server::recording::{RecorderOptions, read_recording, schemas::topic};
use studio_server::session::Session;
use studio_tests::cell;

const TOPICS_PER_TICK: [&str; 6] = [
    topic::EE_POSE,
    topic::TF,
    topic::JOINT_STATES,
    topic::WRENCH,
    topic::GRIPPER,
    topic::SETPOINT,
];

/// Records `ticks` ticks of a free-space tour (with a gripper command and an e-stop near the
/// end, so that events are recorded too); returns the file lengths after each forced flush.
fn record(path: &Path, ticks: u64, flush_every: Option<u64>) -> (Vec<u64>, u64) {
    let c = cell("cell.xml");
    let start = c.state().base_from_ee;
    let mut tour = GoalTour::square_around(start, Gains::TABLE_I, 0.5);
    let options = RecorderOptions {
        flush_every_ticks: flush_every,
        ..RecorderOptions::default()
    };
    let mut session = Session::headless(c);
    session
        .start_recording(path, options)
        .expect("the file is created");
    session.send(&Command::Gripper { g: 0.3 }).expect("valid");
    let mut lengths = Vec::new();
    let stretch = flush_every.unwrap_or(ticks / 2);
    let mut done = 0;
    while done < ticks {
        let n = stretch.min(ticks - done);
        if done + n == ticks {
            session.send(&Command::EStop).expect("valid");
        }
        let r = session.run(Some(&mut tour), n).expect("recording works");
        done += r.ticks;
        lengths.push(std::fs::metadata(path).expect("file exists").len());
    }
    let finished = session
        .stop_recording()
        .expect("the file closes")
        .expect("a recording was running");
    (lengths, finished.events)
}

fn tmp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("a temp dir");
    let p = dir.path().join(name);
    (dir, p)
}

#[test]
fn a_recording_reads_back_with_the_same_number_of_samples() {
    let (_d, path) = tmp("run.mcap");
    let (_, events) = record(&path, 2500, None);
    let r = read_recording(&path).expect("reads back");
    assert_eq!(r.truncated, None);
    assert_eq!(r.demonstration.len(), 2500);
    for t in TOPICS_PER_TICK {
        assert_eq!(
            r.messages_per_topic.get(t),
            Some(&2500),
            "{t}: {:?}",
            r.messages_per_topic
        );
    }
    assert!(events >= 3, "gripper, e-stop, mode change: {events}");
    assert_eq!(
        r.messages_per_topic.get(topic::EVENTS).copied(),
        Some(events as usize)
    );
    assert!(
        r.demonstration.events.iter().any(|e| e.kind == "stopped"),
        "{:?}",
        r.demonstration.events
    );
    r.demonstration.validate().expect("times increase");
    // The waypoints carry the data: 1 ms apart, the gripper closing to g = 0.3, the arm moving.
    let w = &r.demonstration.waypoints;
    assert!((w[1].time_secs - w[0].time_secs - 1e-3).abs() < 1e-9);
    assert!((w.last().map(|x| x.gripper_g).unwrap_or(0.0) - 0.3).abs() < 0.02);
    let moved = (w[w.len() / 3].base_from_ee.translation.vector
        - w[0].base_from_ee.translation.vector)
        .norm();
    assert!(moved > 0.02, "moved {moved}");
    assert!(
        w.iter().all(|x| x.q.iter().any(|q| *q != 0.0)),
        "joint states merged into the waypoints"
    );
}

#[test]
fn a_recording_cut_mid_chunk_reads_back_up_to_its_last_flush() {
    let (_d, path) = tmp("cut.mcap");
    let (lengths, _) = record(&path, 2000, Some(500));
    assert_eq!(lengths.len(), 4);
    // Cut in the middle of the third chunk: the first two flushes (1000 ticks) survive.
    let bytes = std::fs::read(&path).expect("readable");
    let cut = ((lengths[1] + lengths[2]) / 2) as usize;
    let cut_path = path.with_file_name("cut-short.mcap");
    std::fs::write(&cut_path, &bytes[..cut]).expect("writable");
    let r = read_recording(&cut_path).expect("a truncated file still reads");
    assert!(r.truncated.is_some(), "the reader says it was cut short");
    // Everything up to the last flush is there; of the cut chunk, at most what was written.
    let n = r.demonstration.len();
    assert!((1000..1500).contains(&n), "{n} waypoints");
    for t in TOPICS_PER_TICK {
        let c = r.messages_per_topic.get(t).copied().unwrap_or(0);
        assert!((1000..1500).contains(&c), "{t}: {c}");
    }
    let w = &r.demonstration.waypoints;
    assert!(
        w.windows(2)
            .all(|p| (p[1].time_secs - p[0].time_secs - 1e-3).abs() < 1e-9),
        "no gaps"
    );
    assert!(
        w[..1000].iter().all(|x| x.q.iter().any(|q| *q != 0.0)),
        "flushed waypoints are whole"
    );
}

#[test]
fn an_open_recording_is_readable_up_to_its_last_flush() {
    // A crash before `finish`: no summary, no footer; what was flushed is there.
    let (_d, path) = tmp("open.mcap");
    let options = RecorderOptions {
        flush_every_ticks: Some(300),
        ..RecorderOptions::default()
    };
    let mut session = Session::headless(cell("cell.xml"));
    session.start_recording(&path, options).expect("created");
    session.run(None, 900).expect("records");
    let r = read_recording(&path).expect("readable while open");
    assert_eq!(r.demonstration.len(), 900);
    assert!(
        r.truncated
            .as_deref()
            .is_some_and(|t| t.contains("interrupted")),
        "an unfinished recording says so: {:?}",
        r.truncated
    );
    // The official reader opens it too: it ends in a provisional footer after each flush.
    let out = Process::new(python())
        .arg(studio_tests::repo_root().join("tests/python/read_mcap.py"))
        .arg(&path)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "PyPI mcap reader failed on an unfinished recording: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON from the script");
    for t in TOPICS_PER_TICK {
        assert_eq!(v["counts"][t], 900, "{t}: {v}");
    }
    assert_eq!(v["has_summary"], false, "{v}");
    std::mem::forget(session); // as if the process died here: nothing more reaches the disk
}

fn python() -> PathBuf {
    std::env::var_os("EC_STUDIO_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| studio_tests::repo_root().join(".deps/venv/bin/python"))
}

#[test]
fn recordings_open_in_the_pypi_mcap_reader() {
    let (_d, path) = tmp("pypi.mcap");
    let (_, events) = record(&path, 1500, None);
    let py = python();
    assert!(
        py.exists(),
        "the independent reader needs {} (server/scripts/setup.sh creates it)",
        py.display()
    );
    let script = studio_tests::repo_root().join("tests/python/read_mcap.py");
    let out = Process::new(&py)
        .arg(&script)
        .arg(&path)
        .output()
        .expect("python runs");
    assert!(
        out.status.success(),
        "PyPI mcap reader failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON from the script");
    for t in TOPICS_PER_TICK {
        assert_eq!(v["counts"][t], 1500, "{t}: {v}");
    }
    assert_eq!(v["counts"][topic::EVENTS], events);
    assert_eq!(v["counts"][topic::LOG], events);
    assert_eq!(v["schemas"][topic::EE_POSE][0], "foxglove.PoseInFrame");
    assert_eq!(v["schemas"][topic::TF][0], "foxglove.FrameTransform");
    assert_eq!(v["schemas"][topic::LOG][0], "foxglove.Log");
    assert_eq!(v["schemas"][topic::EE_POSE][1], "jsonschema");
    assert_eq!(v["has_summary"], true);
    assert!(v["chunks"].as_u64().unwrap_or(0) >= 1);
    assert_eq!(v["first_pose"]["frame_id"], "base");
}

#[test]
fn a_file_that_is_not_mcap_or_lacks_the_pose_is_named_in_the_error() {
    let (_d, path) = tmp("not.mcap");
    std::fs::write(&path, b"hello, I am not a recording").expect("writable");
    let e = read_recording(&path).expect_err("rejected").to_string();
    assert!(e.contains("not.mcap") && e.contains("MCAP"), "{e}");

    let (_d2, empty) = tmp("empty.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&empty).expect("created"),
    ))
    .expect("writer");
    w.finish().expect("closes");
    drop(w);
    let e = read_recording(&empty)
        .expect_err("no pose channel")
        .to_string();
    assert!(e.contains("/ee_pose") && e.contains("empty.mcap"), "{e}");

    let missing = _d.path().join("missing.mcap");
    let e = read_recording(&missing).expect_err("missing").to_string();
    assert!(e.contains("missing.mcap"), "{e}");
}
