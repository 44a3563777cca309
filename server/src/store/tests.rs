use super::*;
use crate::eval::baseline_policy;
use lfd::synthetic::{demonstration, phase};

fn policy() -> PolicyGraph {
    let demo = demonstration(
        &[phase(0.5, [0.05, 0.0, 0.0], 0.0, 0.0, 1.0)],
        100.0,
        0.0,
        1,
    );
    baseline_policy(&demo, "t")
}

use lfd::policy::PolicyGraph;

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("reads")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn opening_makes_the_layout_and_migrates_the_schema() {
    let tmp = tempfile::tempdir().expect("tmp");
    let root = tmp.path().join("data");
    let (dir, recovered) = DataDir::open(&root).expect("opens");
    assert_eq!(recovered, Recovered::default());
    assert!(dir.recordings().is_dir() && dir.policies().is_dir());
    assert_eq!(
        dir.catalogue().schema_version().expect("version"),
        7,
        "seven migrations so far"
    );
    drop(dir);
    // Opening again migrates nothing and finds nothing to mend.
    let (dir, recovered) = DataDir::open(&root).expect("reopens");
    assert_eq!(recovered, Recovered::default());
    assert!(dir.catalogue().recordings().expect("lists").is_empty());
}

#[test]
fn a_catalogue_newer_than_this_code_is_refused_and_left_as_it_is() {
    let tmp = tempfile::tempdir().expect("tmp");
    drop(DataDir::open(tmp.path()).expect("opens"));
    let db = tmp.path().join("catalogue.sqlite3");
    let conn = rusqlite::Connection::open(&db).expect("opens the file");
    conn.pragma_update(None, "user_version", 8).expect("sets");
    drop(conn);
    let e = DataDir::open(tmp.path()).expect_err("from a newer studio");
    assert!(e.to_string().contains("migrating the schema"), "{e}");
    let conn = rusqlite::Connection::open(&db).expect("opens the file");
    let v: i64 = conn
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .expect("reads");
    assert_eq!(v, 8, "untouched");
}

#[test]
fn a_file_is_not_a_data_folder_and_a_held_folder_is_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let file = tmp.path().join("f");
    std::fs::write(&file, "x").expect("writes");
    let e = DataDir::open(&file).expect_err("a file");
    assert!(e.to_string().contains("is a file"), "{e}");
    let (_held, _) = DataDir::open(tmp.path()).expect("opens");
    let e = DataDir::open(tmp.path()).expect_err("held by another");
    assert!(matches!(e, StoreError::InUse(_)), "{e}");
    assert!(e.to_string().contains("in use"), "{e}");
}

#[test]
fn a_recording_is_listed_while_it_runs_and_complete_when_finished() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (dir, _) = DataDir::open(tmp.path()).expect("opens");
    let c = dir.catalogue();
    let file = c
        .begin_recording::<_, StoreError>("r1", RecordingKind::Manual, Some("cell.xml"), |f| {
            Ok(f.to_string())
        })
        .expect("begins");
    assert_eq!(file, "recordings/r1.mcap");
    let r = c.recording("r1").expect("listed");
    assert_eq!(r.status, RecordingStatus::Recording);
    assert_eq!(r.scene.as_deref(), Some("cell.xml"));
    c.finish_recording(&file, 1500, 3).expect("finishes");
    let r = c.recording("r1").expect("listed");
    assert_eq!(
        (r.status, r.samples, r.events),
        (RecordingStatus::Complete, Some(1500), Some(3))
    );
    assert!(r.finished_at.is_some());
    // Finishing twice is refused: it is no longer running.
    assert!(matches!(
        c.finish_recording(&file, 1, 1),
        Err(StoreError::NotFound { .. })
    ));
}

#[test]
fn a_refused_recording_start_stores_nothing() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (dir, _) = DataDir::open(tmp.path()).expect("opens");
    let c = dir.catalogue();
    c.begin_recording::<_, StoreError>("a", RecordingKind::Manual, None, |_| Ok(()))
        .expect("begins");
    let before = c.recordings().expect("lists");
    // The name is taken.
    let e = c
        .begin_recording::<(), StoreError>("a", RecordingKind::Manual, None, |_| {
            panic!("never runs: the name is taken")
        })
        .expect_err("taken");
    assert!(matches!(e, StoreError::Exists { .. }), "{e}");
    // The file could not be created: the row is rolled back with it.
    let e = c
        .begin_recording::<(), StoreError>("b", RecordingKind::Manual, None, |_| {
            Err(StoreError::Invalid("a recording is already running".into()))
        })
        .expect_err("create failed");
    assert!(e.to_string().contains("already running"), "{e}");
    // A name that cannot be a file name.
    let e = c
        .begin_recording::<(), StoreError>("../x", RecordingKind::Manual, None, |_| Ok(()))
        .expect_err("bad name");
    assert!(e.to_string().contains("'../x'"), "{e}");
    assert_eq!(c.recordings().expect("lists"), before);
}

#[test]
fn reopening_after_a_crash_marks_running_recordings_interrupted_and_adopts_stray_files() {
    let tmp = tempfile::tempdir().expect("tmp");
    {
        let (dir, _) = DataDir::open(tmp.path()).expect("opens");
        dir.catalogue()
            .begin_recording::<_, StoreError>("running", RecordingKind::Manual, None, |f| {
                std::fs::write(tmp.path().join(f), b"not mcap").map_err(io_error(tmp.path()))
            })
            .expect("begins");
        // Killed between creating a file and committing its row.
        std::fs::write(dir.recordings().join("stray.mcap"), b"").expect("writes");
        // Dropped without finishing: what SIGKILL leaves.
    }
    let (dir, recovered) = DataDir::open(tmp.path()).expect("reopens");
    assert_eq!(recovered.interrupted, vec!["running".to_string()]);
    assert_eq!(recovered.adopted, vec!["stray".to_string()]);
    let all = dir.catalogue().recordings().expect("lists");
    assert_eq!(all.len(), 2);
    for r in &all {
        assert_eq!(r.status, RecordingStatus::Interrupted, "{r:?}");
        let note = r.note.as_deref().unwrap_or("");
        assert!(note.contains("does not read back"), "{note}");
    }
    assert!(
        all[1]
            .note
            .as_deref()
            .is_some_and(|n| n.contains("without a catalogue entry"))
    );
    // Nothing more to mend the next time.
    drop(dir);
    let (_, recovered) = DataDir::open(tmp.path()).expect("reopens");
    assert_eq!(recovered, Recovered::default());
}

#[test]
fn policy_versions_are_numbered_per_name_written_whole_and_say_their_version() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (dir, _) = DataDir::open(tmp.path()).expect("opens");
    let p = policy();
    let v1 = dir
        .add_policy_version(NewPolicyVersion {
            name: "puzzle",
            parent_id: None,
            reason: "taught",
            author: "tech",
            policy: &p,
        })
        .expect("v1");
    let v2 = dir
        .add_policy_version(NewPolicyVersion {
            name: "puzzle",
            parent_id: Some(v1.id),
            reason: "correction at p4",
            author: "tech",
            policy: &p,
        })
        .expect("v2");
    assert_eq!((v1.version, v2.version), (1, 2));
    assert_eq!(v2.parent_id, Some(v1.id));
    let text = std::fs::read_to_string(dir.root().join(&v2.file)).expect("file");
    let g = PolicyGraph::from_json(&text).expect("valid policy");
    assert_eq!((g.version, g.parent_version), (2, Some(1)));
    assert_ne!(v1.sha256, v2.sha256, "the version is in the file");
    assert_eq!(
        dir.catalogue()
            .policy_versions(Some("puzzle"))
            .expect("lists"),
        vec![v1, v2]
    );
    // No temporary file is left beside them.
    assert_eq!(
        files_in(&dir.policies()),
        vec!["puzzle-v1.json", "puzzle-v2.json"]
    );
}

#[test]
fn a_refused_policy_version_stores_nothing() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (dir, _) = DataDir::open(tmp.path()).expect("opens");
    let p = policy();
    let new = |name, parent_id, reason| NewPolicyVersion {
        name,
        parent_id,
        reason,
        author: "tech",
        policy: &p,
    };
    let e = dir
        .add_policy_version(new("p", Some(99), "x"))
        .expect_err("unknown parent");
    assert!(e.to_string().contains("parent policy version '99'"), "{e}");
    let e = dir
        .add_policy_version(new("a/b", None, "x"))
        .expect_err("bad name");
    assert!(e.to_string().contains("'a/b'"), "{e}");
    let e = dir
        .add_policy_version(new("p", None, " "))
        .expect_err("no reason");
    assert!(e.to_string().contains("reason"), "{e}");
    assert!(
        dir.catalogue()
            .policy_versions(None)
            .expect("lists")
            .is_empty()
    );
    assert!(files_in(&dir.policies()).is_empty());
    // A file a crash left without its row is replaced by the version that claims its name.
    std::fs::write(dir.policies().join("p-v1.json"), "half").expect("writes");
    let v = dir
        .add_policy_version(new("p", None, "taught"))
        .expect("v1");
    let text = std::fs::read_to_string(dir.root().join(&v.file)).expect("file");
    assert!(PolicyGraph::from_json(&text).is_ok());
}

#[test]
fn an_atomic_write_never_replaces_a_file_and_leaves_no_temporary() {
    let tmp = tempfile::tempdir().expect("tmp");
    let path = tmp.path().join("x.json");
    write_atomically(&path, b"one").expect("writes");
    let e = write_atomically(&path, b"two").expect_err("exists");
    assert!(matches!(e, StoreError::Exists { .. }), "{e}");
    assert_eq!(std::fs::read(&path).expect("reads"), b"one");
    assert_eq!(files_in(tmp.path()), vec!["x.json"]);
}

#[test]
fn an_evaluation_running_when_the_studio_stopped_is_found_interrupted() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (done, running) = {
        let (dir, _) = DataDir::open(tmp.path()).expect("opens");
        let v = dir
            .add_policy_version(NewPolicyVersion {
                name: "p",
                parent_id: None,
                reason: "taught",
                author: "tech",
                policy: &policy(),
            })
            .expect("a version");
        let plan = serde_json::json!({ "trials": 2 });
        let c = dir.catalogue();
        let done = c.add_evaluation(v.id, "t", &plan).expect("listed").id;
        let report = serde_json::json!({ "results": [] });
        c.finish_evaluation(done, "succeeded", None, Some(&report))
            .expect("finished");
        let running = c.add_evaluation(v.id, "t", &plan).expect("listed");
        assert_eq!(running.status, "running");
        (done, running.id)
    };
    let (dir, recovered) = DataDir::open(tmp.path()).expect("reopens");
    assert_eq!(recovered.evaluations, vec![running]);
    let c = dir.catalogue();
    assert_eq!(c.evaluation(done).expect("kept").status, "succeeded");
    let r = c.evaluation(running).expect("kept");
    assert_eq!(r.status, "interrupted");
    assert!(r.failure.is_some_and(|f| f.contains("stopped")));
    assert!(matches!(
        c.evaluation(99),
        Err(StoreError::NotFound {
            what: "evaluation",
            ..
        })
    ));
}

#[test]
fn a_correction_is_accepted_with_its_version_together_and_only_once_recorded() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (dir, _) = DataDir::open(tmp.path()).expect("opens");
    let v1 = dir
        .add_policy_version(NewPolicyVersion {
            name: "p",
            parent_id: None,
            reason: "taught",
            author: "test",
            policy: &policy(),
        })
        .expect("stored");
    let c = dir.catalogue();
    let exec = c
        .add_execution(v1.id, "t", "v", 0, &serde_json::json!({}), None)
        .expect("listed");
    let req = c
        .add_correction_request(
            exec.id,
            "p1",
            "MakingContact",
            "a timeout",
            "m",
            &serde_json::json!({}),
        )
        .expect("listed");
    let graph = policy();
    let new = |reason| NewPolicyVersion {
        name: "p",
        parent_id: Some(v1.id),
        reason,
        author: "test",
        policy: &graph,
    };
    // Open: nothing is recorded yet — refused, no version stored.
    let e = dir
        .accept_correction(req.id, new("correction"))
        .expect_err("not recorded");
    assert!(e.to_string().contains("is open, not recorded"), "{e}");
    assert_eq!(c.policy_versions(Some("p")).expect("lists").len(), 1);
    c.mark_correction_recorded(req.id, "correction-1")
        .expect("recorded");
    let (v2, row) = dir
        .accept_correction(req.id, new("correction"))
        .expect("accepted");
    assert_eq!((v2.version, v2.parent_id), (2, Some(v1.id)));
    assert_eq!(
        (row.status.as_str(), row.policy_id),
        ("accepted", Some(v2.id))
    );
    let e = dir
        .accept_correction(req.id, new("again"))
        .expect_err("accepted already");
    assert!(e.to_string().contains("is accepted"), "{e}");
    assert_eq!(c.policy_versions(Some("p")).expect("lists").len(), 2);
}
