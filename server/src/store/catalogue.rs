//! The SQLite catalogue: one connection behind a mutex (SQLite serialises writers anyway),
//! WAL with `synchronous = FULL` (a committed row survives power loss), foreign keys on, the
//! schema brought up to date by numbered migrations (`PRAGMA user_version`) at every open.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use lfd::policy::PolicyGraph;
use rusqlite::{Connection, OptionalExtension, params};
use rusqlite_migration::{M, Migrations};
use serde::Serialize;
use sha2::{Digest, Sha256};

use super::files::write_atomically;
use super::{Result, StoreError, io_error};

/// The schema, oldest first. A migration is never edited once released: change the schema by
/// appending one (each runs in its own transaction; a database newer than this code is refused).
const MIGRATIONS: &[M<'static>] = &[
    M::up(
        "CREATE TABLE recordings (
        id          INTEGER PRIMARY KEY,
        name        TEXT NOT NULL UNIQUE,
        file        TEXT NOT NULL UNIQUE,
        kind        TEXT NOT NULL CHECK (kind IN ('manual', 'demonstration', 'execution', 'correction')),
        status      TEXT NOT NULL CHECK (status IN ('recording', 'complete', 'interrupted')),
        scene       TEXT,
        started_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        finished_at TEXT,
        samples     INTEGER,
        events      INTEGER,
        note        TEXT
    );
    CREATE TABLE policies (
        id         INTEGER PRIMARY KEY,
        name       TEXT NOT NULL,
        version    INTEGER NOT NULL CHECK (version >= 1),
        parent_id  INTEGER REFERENCES policies(id),
        reason     TEXT NOT NULL,
        author     TEXT NOT NULL,
        file       TEXT NOT NULL UNIQUE,
        sha256     TEXT NOT NULL,
        created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        UNIQUE (name, version)
    );",
    ),
    M::up(
        "CREATE TABLE demonstrations (
        id           INTEGER PRIMARY KEY,
        recording_id INTEGER NOT NULL UNIQUE REFERENCES recordings(id),
        task         TEXT NOT NULL,
        variant      TEXT NOT NULL,
        seed         INTEGER NOT NULL,
        style        TEXT NOT NULL,
        stages       TEXT NOT NULL,
        problem      TEXT,
        created_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
    );",
    ),
    M::up(
        "CREATE TABLE segmentations (
        id               INTEGER PRIMARY KEY,
        demonstration_id INTEGER NOT NULL REFERENCES demonstrations(id),
        revision         INTEGER NOT NULL CHECK (revision >= 1),
        edit             TEXT NOT NULL,
        segments         TEXT NOT NULL,
        boundaries       TEXT NOT NULL,
        author           TEXT NOT NULL,
        approved_at      TEXT,
        created_at       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        UNIQUE (demonstration_id, revision)
    );",
    ),
    M::up(
        "CREATE TABLE executions (
        id           INTEGER PRIMARY KEY,
        policy_id    INTEGER NOT NULL REFERENCES policies(id),
        task         TEXT NOT NULL,
        variant      TEXT NOT NULL,
        seed         INTEGER NOT NULL,
        setup        TEXT NOT NULL,
        recording_id INTEGER REFERENCES recordings(id),
        status       TEXT NOT NULL
                     CHECK (status IN ('running', 'succeeded', 'failed', 'cancelled', 'interrupted')),
        failure      TEXT,
        outcome      TEXT,
        started_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        finished_at  TEXT
    );
    CREATE TABLE correction_requests (
        id           INTEGER PRIMARY KEY,
        execution_id INTEGER NOT NULL REFERENCES executions(id),
        node         TEXT NOT NULL,
        expected     TEXT NOT NULL,
        observed     TEXT NOT NULL,
        message      TEXT NOT NULL,
        request      TEXT NOT NULL,
        status       TEXT NOT NULL DEFAULT 'open' CHECK (status IN ('open', 'recorded', 'dismissed')),
        created_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
    );",
    ),
    M::up(
        "CREATE TABLE evaluations (
        id           INTEGER PRIMARY KEY,
        policy_id    INTEGER NOT NULL REFERENCES policies(id),
        task         TEXT NOT NULL,
        plan         TEXT NOT NULL,
        status       TEXT NOT NULL
                     CHECK (status IN ('running', 'succeeded', 'failed', 'cancelled', 'interrupted')),
        failure      TEXT,
        report       TEXT,
        started_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        finished_at  TEXT
    );",
    ),
    M::up(
        "ALTER TABLE correction_requests ADD COLUMN recording_id INTEGER REFERENCES recordings(id);",
    ),
    // A correction accepted into the policy: the status `accepted` and the version it made
    // (SQLite cannot widen a CHECK in place: the table is rebuilt, rows kept).
    M::up(
        "CREATE TABLE correction_requests_v2 (
        id           INTEGER PRIMARY KEY,
        execution_id INTEGER NOT NULL REFERENCES executions(id),
        node         TEXT NOT NULL,
        expected     TEXT NOT NULL,
        observed     TEXT NOT NULL,
        message      TEXT NOT NULL,
        request      TEXT NOT NULL,
        status       TEXT NOT NULL DEFAULT 'open'
                     CHECK (status IN ('open', 'recorded', 'accepted', 'dismissed')),
        created_at   TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
        recording_id INTEGER REFERENCES recordings(id),
        policy_id    INTEGER REFERENCES policies(id)
    );
    INSERT INTO correction_requests_v2
        (id, execution_id, node, expected, observed, message, request, status, created_at,
         recording_id)
        SELECT id, execution_id, node, expected, observed, message, request, status,
               created_at, recording_id FROM correction_requests;
    DROP TABLE correction_requests;
    ALTER TABLE correction_requests_v2 RENAME TO correction_requests;",
    ),
];

/// What a recording is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RecordingKind {
    /// Started by hand (the recordings API).
    Manual,
    /// A demonstration (guided or scripted).
    Demonstration,
    /// A policy's execution.
    Execution,
    /// A technician's correction.
    Correction,
}

/// Where a recording stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum RecordingStatus {
    /// Being written.
    Recording,
    /// Closed with its footer.
    Complete,
    /// The studio stopped while it ran: the file reads back to its last flush.
    Interrupted,
}

fn kind_str(k: RecordingKind) -> &'static str {
    match k {
        RecordingKind::Manual => "manual",
        RecordingKind::Demonstration => "demonstration",
        RecordingKind::Execution => "execution",
        RecordingKind::Correction => "correction",
    }
}

fn parse_kind(s: &str) -> RecordingKind {
    match s {
        "demonstration" => RecordingKind::Demonstration,
        "execution" => RecordingKind::Execution,
        "correction" => RecordingKind::Correction,
        _ => RecordingKind::Manual,
    }
}

fn parse_status(s: &str) -> RecordingStatus {
    match s {
        "recording" => RecordingStatus::Recording,
        "complete" => RecordingStatus::Complete,
        _ => RecordingStatus::Interrupted,
    }
}

/// A recording as the catalogue lists it.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Recording {
    pub id: i64,
    pub name: String,
    /// Its file, relative to the data folder.
    pub file: String,
    pub kind: RecordingKind,
    pub status: RecordingStatus,
    /// The scene of the cell it was recorded on.
    pub scene: Option<String>,
    /// UTC, RFC 3339.
    pub started_at: String,
    pub finished_at: Option<String>,
    /// `/ee_pose` messages (1 kHz samples) in the file, once it is closed or recovered.
    pub samples: Option<u64>,
    /// Cell events in the file.
    pub events: Option<u64>,
    /// What recovery found, for an interrupted one.
    pub note: Option<String>,
}

/// A demonstration as the catalogue lists it: its recording and how it was given.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct DemonstrationRow {
    pub id: i64,
    /// The recording's name.
    pub recording: String,
    pub task: String,
    pub variant: String,
    /// The scripted person's seed (style, tremor, sensor episode).
    pub seed: u64,
    /// The style drawn, as `Style::describe` writes it.
    pub style: String,
    /// Success stages reached when it ended (stage → reached), judged on ground truth.
    #[schema(value_type = Object)]
    pub stages: serde_json::Value,
    /// Why the program ended early, if it did.
    pub problem: Option<String>,
    pub created_at: String,
}

/// A demonstration to list.
#[derive(Debug, Clone)]
pub struct NewDemonstration<'a> {
    pub recording: &'a str,
    pub task: &'a str,
    pub variant: &'a str,
    pub seed: u64,
    pub style: &'a str,
    pub stages: &'a serde_json::Value,
    pub problem: Option<&'a str>,
}

/// One revision of a demonstration's segmentation: its segments and boundaries (the plot
/// data is the demonstration's, recomputed), what edit made it, whether it is approved.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct SegmentationRevision {
    pub id: i64,
    pub demonstration_id: i64,
    /// 1 is the automatic segmentation; each edit, undo or approval adds one.
    pub revision: i64,
    /// The edit that made it (`{"edit":"automatic"}`, a `SegmentEdit`, `{"edit":"undo"}`).
    #[schema(value_type = Object)]
    pub edit: serde_json::Value,
    /// `lfd::segmentation::Segment`s.
    #[schema(value_type = Vec<Object>)]
    pub segments: serde_json::Value,
    /// `lfd::segmentation::Boundary`s.
    #[schema(value_type = Vec<Object>)]
    pub boundaries: serde_json::Value,
    pub author: String,
    pub approved_at: Option<String>,
    pub created_at: String,
}

const SEGMENTATION_COLUMNS: &str = "id, demonstration_id, revision, edit, segments, boundaries, \
    author, approved_at, created_at";

fn segmentation_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<SegmentationRevision> {
    let json = |i: usize| -> rusqlite::Result<serde_json::Value> {
        let s: String = r.get(i)?;
        Ok(serde_json::from_str(&s).unwrap_or(serde_json::Value::Null))
    };
    Ok(SegmentationRevision {
        id: r.get(0)?,
        demonstration_id: r.get(1)?,
        revision: r.get(2)?,
        edit: json(3)?,
        segments: json(4)?,
        boundaries: json(5)?,
        author: r.get(6)?,
        approved_at: r.get(7)?,
        created_at: r.get(8)?,
    })
}

/// A policy's execution on the cell.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ExecutionRow {
    pub id: i64,
    pub policy_id: i64,
    pub task: String,
    pub variant: String,
    pub seed: u64,
    /// How the cell was set up (fixture shift, …).
    #[schema(value_type = Object)]
    pub setup: serde_json::Value,
    /// Its recording's name.
    pub recording: Option<String>,
    /// `running`, `succeeded`, `failed`, `cancelled`, `interrupted`.
    pub status: String,
    /// Why it failed, in words.
    pub failure: Option<String>,
    /// Stages reached, nodes run, the largest force.
    #[schema(value_type = Option<Object>)]
    pub outcome: Option<serde_json::Value>,
    pub started_at: String,
    pub finished_at: Option<String>,
}

/// An evaluation of a policy version on headless cells: its plan, and its report when done.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct EvaluationRow {
    pub id: i64,
    pub policy_id: i64,
    pub task: String,
    /// Variants, trials, first seed, sensor.
    #[schema(value_type = Object)]
    pub plan: serde_json::Value,
    /// `running`, `succeeded`, `failed`, `cancelled`, `interrupted`.
    pub status: String,
    /// Why it failed or stopped, in words.
    pub failure: Option<String>,
    /// The evaluation report (`studio eval --json`'s).
    #[schema(value_type = Option<Object>)]
    pub report: Option<serde_json::Value>,
    pub started_at: String,
    pub finished_at: Option<String>,
}

const EVALUATION_COLUMNS: &str =
    "id, policy_id, task, plan, status, failure, report, started_at, finished_at";

fn evaluation_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<EvaluationRow> {
    let json = |s: Option<String>| s.and_then(|s| serde_json::from_str(&s).ok());
    Ok(EvaluationRow {
        id: r.get(0)?,
        policy_id: r.get(1)?,
        task: r.get(2)?,
        plan: json(r.get(3)?).unwrap_or(serde_json::Value::Null),
        status: r.get(4)?,
        failure: r.get(5)?,
        report: json(r.get(6)?),
        started_at: r.get(7)?,
        finished_at: r.get(8)?,
    })
}

/// A correction the executor asked for: what it expected and what it observed.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct CorrectionRow {
    pub id: i64,
    pub execution_id: i64,
    pub node: String,
    pub expected: String,
    pub observed: String,
    /// The prompt, in words.
    pub message: String,
    /// The whole request (pose, wrench, gripper where it stopped).
    #[schema(value_type = Object)]
    pub request: serde_json::Value,
    /// `open`, `recorded` (a correction was recorded), `accepted` (it was folded into a new
    /// policy version), `dismissed`.
    pub status: String,
    pub created_at: String,
    /// The technician's correction recording, once one was recorded.
    pub recording: Option<String>,
    /// The policy version the accepted correction made (its catalogue id).
    pub policy_id: Option<i64>,
}

const EXECUTION_COLUMNS: &str = "e.id, e.policy_id, e.task, e.variant, e.seed, e.setup, r.name, \
    e.status, e.failure, e.outcome, e.started_at, e.finished_at";

fn execution_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<ExecutionRow> {
    let json = |s: Option<String>| s.and_then(|s| serde_json::from_str(&s).ok());
    Ok(ExecutionRow {
        id: r.get(0)?,
        policy_id: r.get(1)?,
        task: r.get(2)?,
        variant: r.get(3)?,
        seed: r.get::<_, i64>(4)?.max(0) as u64,
        setup: json(r.get(5)?).unwrap_or(serde_json::Value::Null),
        recording: r.get(6)?,
        status: r.get(7)?,
        failure: r.get(8)?,
        outcome: json(r.get(9)?),
        started_at: r.get(10)?,
        finished_at: r.get(11)?,
    })
}

const CORRECTION_COLUMNS: &str = "id, execution_id, node, expected, observed, message, request, \
    status, created_at, (SELECT name FROM recordings WHERE recordings.id = recording_id), \
    policy_id";

fn correction_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<CorrectionRow> {
    let request: String = r.get(6)?;
    Ok(CorrectionRow {
        id: r.get(0)?,
        execution_id: r.get(1)?,
        node: r.get(2)?,
        expected: r.get(3)?,
        observed: r.get(4)?,
        message: r.get(5)?,
        request: serde_json::from_str(&request).unwrap_or(serde_json::Value::Null),
        status: r.get(7)?,
        created_at: r.get(8)?,
        recording: r.get(9)?,
        policy_id: r.get(10)?,
    })
}

/// A policy version to store.
#[derive(Debug, Clone)]
pub struct NewPolicyVersion<'a> {
    /// The policy's name (versions are numbered per name).
    pub name: &'a str,
    /// The version it was made from (its catalogue id), if any.
    pub parent_id: Option<i64>,
    /// Why it exists: "taught", "augmented", "correction at p4", "imported".
    pub reason: &'a str,
    /// Who made it.
    pub author: &'a str,
    pub policy: &'a PolicyGraph,
}

/// A stored policy version.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct PolicyVersion {
    pub id: i64,
    pub name: String,
    pub version: i64,
    pub parent_id: Option<i64>,
    pub reason: String,
    pub author: String,
    /// Its JSON file, relative to the data folder.
    pub file: String,
    /// SHA-256 of the file (what evaluation reports name the policy by).
    pub sha256: String,
    pub created_at: String,
}

/// The catalogue database.
#[derive(Debug)]
pub struct Catalogue {
    path: PathBuf,
    conn: Mutex<Connection>,
}

fn sql_error(path: &Path) -> impl Fn(rusqlite::Error) -> StoreError + '_ {
    move |e| StoreError::Sqlite {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn is_unique_violation(e: &rusqlite::Error) -> bool {
    matches!(
        e,
        rusqlite::Error::SqliteFailure(f, _)
            if f.extended_code == rusqlite::ffi::SQLITE_CONSTRAINT_UNIQUE
    )
}

const RECORDING_COLUMNS: &str =
    "id, name, file, kind, status, scene, started_at, finished_at, samples, events, note";

fn recording_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<Recording> {
    Ok(Recording {
        id: r.get(0)?,
        name: r.get(1)?,
        file: r.get(2)?,
        kind: parse_kind(&r.get::<_, String>(3)?),
        status: parse_status(&r.get::<_, String>(4)?),
        scene: r.get(5)?,
        started_at: r.get(6)?,
        finished_at: r.get(7)?,
        samples: r.get::<_, Option<i64>>(8)?.map(|n| n.max(0) as u64),
        events: r.get::<_, Option<i64>>(9)?.map(|n| n.max(0) as u64),
        note: r.get(10)?,
    })
}

const POLICY_COLUMNS: &str =
    "id, name, version, parent_id, reason, author, file, sha256, created_at";

fn policy_row(r: &rusqlite::Row<'_>) -> rusqlite::Result<PolicyVersion> {
    Ok(PolicyVersion {
        id: r.get(0)?,
        name: r.get(1)?,
        version: r.get(2)?,
        parent_id: r.get(3)?,
        reason: r.get(4)?,
        author: r.get(5)?,
        file: r.get(6)?,
        sha256: r.get(7)?,
        created_at: r.get(8)?,
    })
}

impl Catalogue {
    /// Opens (or creates) the database at `path` and migrates it.
    pub(super) fn open(path: &Path) -> Result<Catalogue> {
        let err = sql_error(path);
        let mut conn = Connection::open(path).map_err(&err)?;
        conn.busy_timeout(std::time::Duration::from_secs(5))
            .map_err(&err)?;
        conn.pragma_update(None, "journal_mode", "WAL")
            .map_err(&err)?;
        conn.pragma_update(None, "synchronous", "FULL")
            .map_err(&err)?;
        conn.pragma_update(None, "foreign_keys", true)
            .map_err(&err)?;
        Migrations::from_slice(MIGRATIONS)
            .to_latest(&mut conn)
            .map_err(|e| StoreError::Sqlite {
                path: path.display().to_string(),
                reason: format!("migrating the schema: {e}"),
            })?;
        Ok(Catalogue {
            path: path.to_path_buf(),
            conn: Mutex::new(conn),
        })
    }

    /// The schema version (the number of migrations applied).
    pub fn schema_version(&self) -> Result<i64> {
        self.lock()
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .map_err(sql_error(&self.path))
    }

    /// Every row `sql` selects with `params`, read by `row`.
    fn query_all<T, P: rusqlite::Params>(
        &self,
        sql: &str,
        params: P,
        row: impl FnMut(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>> {
        let err = sql_error(&self.path);
        let conn = self.lock();
        let mut q = conn.prepare(sql).map_err(&err)?;
        let rows = q.query_map(params, row).map_err(&err)?;
        rows.collect::<rusqlite::Result<Vec<_>>>().map_err(&err)
    }

    fn lock(&self) -> MutexGuard<'_, Connection> {
        // A panic while holding the connection leaves no half transaction (it rolls back on
        // drop), so the connection is still good.
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Every recording, oldest first.
    pub fn recordings(&self) -> Result<Vec<Recording>> {
        self.query_all(
            &format!("SELECT {RECORDING_COLUMNS} FROM recordings ORDER BY id"),
            [],
            recording_row,
        )
    }

    /// The recording named `name`.
    pub fn recording(&self, name: &str) -> Result<Recording> {
        self.lock()
            .query_row(
                &format!("SELECT {RECORDING_COLUMNS} FROM recordings WHERE name = ?1"),
                [name],
                recording_row,
            )
            .optional()
            .map_err(sql_error(&self.path))?
            .ok_or_else(|| StoreError::NotFound {
                what: "recording",
                name: name.into(),
            })
    }

    /// Lists a new recording `name` (its file `recordings/NAME.mcap`) as `recording`, and runs
    /// `create` — which creates the file and starts writing it — inside the same transaction:
    /// if `create` fails, or the name is taken, nothing is stored. Returns what `create` gave.
    pub fn begin_recording<T, E: From<StoreError>>(
        &self,
        name: &str,
        kind: RecordingKind,
        scene: Option<&str>,
        create: impl FnOnce(&str) -> std::result::Result<T, E>,
    ) -> std::result::Result<T, E> {
        super::files::check_name("recording", name)?;
        let err = sql_error(&self.path);
        let file = format!("recordings/{name}.mcap");
        let mut conn = self.lock();
        let tx = conn.transaction().map_err(&err)?;
        tx.execute(
            "INSERT INTO recordings (name, file, kind, status, scene) VALUES (?1, ?2, ?3, 'recording', ?4)",
            params![name, file, kind_str(kind), scene],
        )
        .map_err(|e| {
            if is_unique_violation(&e) {
                StoreError::Exists {
                    what: "recording",
                    name: name.into(),
                }
            } else {
                err(e)
            }
        })?;
        let made = create(&file)?;
        tx.commit().map_err(&err)?;
        Ok(made)
    }

    /// Marks the recording whose file is `file` (relative to the data folder) complete.
    pub fn finish_recording(&self, file: &str, samples: u64, events: u64) -> Result<()> {
        let n = self
            .lock()
            .execute(
                "UPDATE recordings SET status = 'complete', samples = ?2, events = ?3,
                 finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE file = ?1 AND status = 'recording'",
                params![file, samples as i64, events as i64],
            )
            .map_err(sql_error(&self.path))?;
        if n == 1 {
            Ok(())
        } else {
            Err(StoreError::NotFound {
                what: "running recording",
                name: file.into(),
            })
        }
    }

    pub(super) fn mark_interrupted(
        &self,
        id: i64,
        samples: u64,
        events: u64,
        note: &str,
    ) -> Result<()> {
        self.lock()
            .execute(
                "UPDATE recordings SET status = 'interrupted', samples = ?2, events = ?3, note = ?4
                 WHERE id = ?1",
                params![id, samples as i64, events as i64, note],
            )
            .map_err(sql_error(&self.path))?;
        Ok(())
    }

    pub(super) fn adopt_recording(
        &self,
        name: &str,
        file: &str,
        samples: u64,
        events: u64,
        note: &str,
    ) -> Result<()> {
        self.lock()
            .execute(
                "INSERT INTO recordings (name, file, kind, status, samples, events, note)
                 VALUES (?1, ?2, 'manual', 'interrupted', ?3, ?4, ?5)",
                params![name, file, samples as i64, events as i64, note],
            )
            .map_err(sql_error(&self.path))?;
        Ok(())
    }

    /// Lists a demonstration of the recording `new.recording` (which must be listed).
    pub fn add_demonstration(&self, new: NewDemonstration<'_>) -> Result<DemonstrationRow> {
        let err = sql_error(&self.path);
        let conn = self.lock();
        let recording_id: i64 = conn
            .query_row(
                "SELECT id FROM recordings WHERE name = ?1",
                [new.recording],
                |r| r.get(0),
            )
            .optional()
            .map_err(&err)?
            .ok_or_else(|| StoreError::NotFound {
                what: "recording",
                name: new.recording.into(),
            })?;
        let id: i64 = conn
            .query_row(
                "INSERT INTO demonstrations (recording_id, task, variant, seed, style, stages, problem)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) RETURNING id",
                params![
                    recording_id,
                    new.task,
                    new.variant,
                    new.seed as i64,
                    new.style,
                    new.stages.to_string(),
                    new.problem
                ],
                |r| r.get(0),
            )
            .map_err(&err)?;
        drop(conn);
        self.demonstrations()?
            .into_iter()
            .find(|d| d.id == id)
            .ok_or_else(|| StoreError::NotFound {
                what: "demonstration",
                name: id.to_string(),
            })
    }

    /// Every demonstration, oldest first.
    pub fn demonstrations(&self) -> Result<Vec<DemonstrationRow>> {
        self.query_all(
            "SELECT d.id, r.name, d.task, d.variant, d.seed, d.style, d.stages, d.problem,
                        d.created_at
                 FROM demonstrations d JOIN recordings r ON r.id = d.recording_id ORDER BY d.id",
            [],
            |r| {
                let stages: String = r.get(6)?;
                Ok(DemonstrationRow {
                    id: r.get(0)?,
                    recording: r.get(1)?,
                    task: r.get(2)?,
                    variant: r.get(3)?,
                    seed: r.get::<_, i64>(4)?.max(0) as u64,
                    style: r.get(5)?,
                    stages: serde_json::from_str(&stages).unwrap_or(serde_json::Value::Null),
                    problem: r.get(7)?,
                    created_at: r.get(8)?,
                })
            },
        )
    }

    /// The demonstration `id`.
    pub fn demonstration(&self, id: i64) -> Result<DemonstrationRow> {
        self.demonstrations()?
            .into_iter()
            .find(|d| d.id == id)
            .ok_or_else(|| StoreError::NotFound {
                what: "demonstration",
                name: id.to_string(),
            })
    }

    /// Every revision of demonstration `demo`'s segmentation, oldest first.
    pub fn segmentation_revisions(&self, demo: i64) -> Result<Vec<SegmentationRevision>> {
        self.query_all(
            &format!(
                "SELECT {SEGMENTATION_COLUMNS} FROM segmentations WHERE demonstration_id = ?1
                 ORDER BY revision"
            ),
            [demo],
            segmentation_row,
        )
    }

    /// Adds the next revision of demonstration `demo`'s segmentation, made by `edit`, when
    /// the latest is `expected_latest` (None: there is none yet); another writer having added
    /// one in between is refused (`Exists`), so two edits never build on the same revision.
    pub fn add_segmentation_revision(
        &self,
        demo: i64,
        expected_latest: Option<i64>,
        edit: &serde_json::Value,
        segments: &serde_json::Value,
        boundaries: &serde_json::Value,
        author: &str,
    ) -> Result<SegmentationRevision> {
        let err = sql_error(&self.path);
        let mut conn = self.lock();
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(&err)?;
        let latest: Option<i64> = tx
            .query_row(
                "SELECT MAX(revision) FROM segmentations WHERE demonstration_id = ?1",
                [demo],
                |r| r.get(0),
            )
            .map_err(&err)?;
        if latest != expected_latest {
            return Err(StoreError::Exists {
                what: "segmentation revision",
                name: format!("{}", latest.unwrap_or(0) + 1),
            });
        }
        let id: i64 = tx
            .query_row(
                "INSERT INTO segmentations (demonstration_id, revision, edit, segments, boundaries, author)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING id",
                params![
                    demo,
                    latest.unwrap_or(0) + 1,
                    edit.to_string(),
                    segments.to_string(),
                    boundaries.to_string(),
                    author
                ],
                |r| r.get(0),
            )
            .map_err(&err)?;
        let row = tx
            .query_row(
                &format!("SELECT {SEGMENTATION_COLUMNS} FROM segmentations WHERE id = ?1"),
                [id],
                segmentation_row,
            )
            .map_err(&err)?;
        tx.commit().map_err(&err)?;
        Ok(row)
    }

    /// Marks revision `revision` of demonstration `demo`'s segmentation approved.
    pub fn approve_segmentation(&self, demo: i64, revision: i64) -> Result<SegmentationRevision> {
        let err = sql_error(&self.path);
        let conn = self.lock();
        let n = conn
            .execute(
                "UPDATE segmentations SET approved_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
                 WHERE demonstration_id = ?1 AND revision = ?2 AND approved_at IS NULL",
                params![demo, revision],
            )
            .map_err(&err)?;
        let row = conn
            .query_row(
                &format!(
                    "SELECT {SEGMENTATION_COLUMNS} FROM segmentations
                     WHERE demonstration_id = ?1 AND revision = ?2"
                ),
                params![demo, revision],
                segmentation_row,
            )
            .optional()
            .map_err(&err)?
            .ok_or_else(|| StoreError::NotFound {
                what: "segmentation revision",
                name: revision.to_string(),
            })?;
        if n == 0 {
            tracing::debug!(demo, revision, "already approved");
        }
        Ok(row)
    }

    /// Lists an execution of policy version `policy_id` as running (with its recording).
    pub fn add_execution(
        &self,
        policy_id: i64,
        task: &str,
        variant: &str,
        seed: u64,
        setup: &serde_json::Value,
        recording: Option<&str>,
    ) -> Result<ExecutionRow> {
        let err = sql_error(&self.path);
        let id: i64 = {
            let conn = self.lock();
            conn.query_row(
                "INSERT INTO executions (policy_id, task, variant, seed, setup, recording_id, status)
                 VALUES (?1, ?2, ?3, ?4, ?5, (SELECT id FROM recordings WHERE name = ?6), 'running')
                 RETURNING id",
                params![policy_id, task, variant, seed as i64, setup.to_string(), recording],
                |r| r.get(0),
            )
            .map_err(&err)?
        };
        self.execution(id)
    }

    /// Ends execution `id` with `status` (and why it failed, and what it did).
    pub fn finish_execution(
        &self,
        id: i64,
        status: &str,
        failure: Option<&str>,
        outcome: &serde_json::Value,
    ) -> Result<ExecutionRow> {
        self.lock()
            .execute(
                "UPDATE executions SET status = ?2, failure = ?3, outcome = ?4,
                 finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1",
                params![id, status, failure, outcome.to_string()],
            )
            .map_err(sql_error(&self.path))?;
        self.execution(id)
    }

    /// Execution `id`.
    pub fn execution(&self, id: i64) -> Result<ExecutionRow> {
        self.lock()
            .query_row(
                &format!(
                    "SELECT {EXECUTION_COLUMNS} FROM executions e
                     LEFT JOIN recordings r ON r.id = e.recording_id WHERE e.id = ?1"
                ),
                [id],
                execution_row,
            )
            .optional()
            .map_err(sql_error(&self.path))?
            .ok_or_else(|| StoreError::NotFound {
                what: "execution",
                name: id.to_string(),
            })
    }

    /// Links execution `id` to the recording `name`.
    pub fn link_execution_recording(&self, id: i64, name: &str) -> Result<()> {
        self.lock()
            .execute(
                "UPDATE executions SET recording_id = (SELECT id FROM recordings WHERE name = ?2)
                 WHERE id = ?1",
                params![id, name],
            )
            .map_err(sql_error(&self.path))?;
        Ok(())
    }

    /// Deletes execution `id`, which nothing refers to yet (a start that was refused).
    pub fn delete_execution(&self, id: i64) -> Result<()> {
        self.lock()
            .execute(
                "DELETE FROM executions WHERE id = ?1 AND NOT EXISTS
                 (SELECT 1 FROM correction_requests WHERE execution_id = ?1)",
                [id],
            )
            .map_err(sql_error(&self.path))?;
        Ok(())
    }

    /// Every execution, oldest first.
    pub fn executions(&self) -> Result<Vec<ExecutionRow>> {
        self.query_all(
            &format!(
                "SELECT {EXECUTION_COLUMNS} FROM executions e
                 LEFT JOIN recordings r ON r.id = e.recording_id ORDER BY e.id"
            ),
            [],
            execution_row,
        )
    }

    /// Lists a correction request of execution `execution_id`.
    pub fn add_correction_request(
        &self,
        execution_id: i64,
        node: &str,
        expected: &str,
        observed: &str,
        message: &str,
        request: &serde_json::Value,
    ) -> Result<CorrectionRow> {
        let err = sql_error(&self.path);
        let conn = self.lock();
        conn.query_row(
            &format!(
                "INSERT INTO correction_requests (execution_id, node, expected, observed, message, request)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6) RETURNING {CORRECTION_COLUMNS}"
            ),
            params![execution_id, node, expected, observed, message, request.to_string()],
            correction_row,
        )
        .map_err(&err)
    }

    /// Correction request `id`.
    pub fn correction_request(&self, id: i64) -> Result<CorrectionRow> {
        self.lock()
            .query_row(
                &format!("SELECT {CORRECTION_COLUMNS} FROM correction_requests WHERE id = ?1"),
                [id],
                correction_row,
            )
            .optional()
            .map_err(sql_error(&self.path))?
            .ok_or_else(|| StoreError::NotFound {
                what: "correction request",
                name: id.to_string(),
            })
    }

    /// Marks open correction request `id` recorded by the recording `name` (a request already
    /// recorded takes the new recording).
    pub fn mark_correction_recorded(&self, id: i64, name: &str) -> Result<CorrectionRow> {
        let n = self
            .lock()
            .execute(
                "UPDATE correction_requests SET status = 'recorded',
                 recording_id = (SELECT id FROM recordings WHERE name = ?2)
                 WHERE id = ?1 AND status IN ('open', 'recorded')",
                params![id, name],
            )
            .map_err(sql_error(&self.path))?;
        let row = self.correction_request(id)?;
        if n == 0 {
            return Err(StoreError::Conflict(format!(
                "correction request {id} is {}, not open or recorded",
                row.status
            )));
        }
        Ok(row)
    }

    /// Every correction request, oldest first.
    pub fn correction_requests(&self) -> Result<Vec<CorrectionRow>> {
        self.query_all(
            &format!("SELECT {CORRECTION_COLUMNS} FROM correction_requests ORDER BY id"),
            [],
            correction_row,
        )
    }

    /// Lists an evaluation of policy version `policy_id` as running.
    pub fn add_evaluation(
        &self,
        policy_id: i64,
        task: &str,
        plan: &serde_json::Value,
    ) -> Result<EvaluationRow> {
        let err = sql_error(&self.path);
        let conn = self.lock();
        conn.query_row(
            &format!(
                "INSERT INTO evaluations (policy_id, task, plan, status)
                 VALUES (?1, ?2, ?3, 'running') RETURNING {EVALUATION_COLUMNS}"
            ),
            params![policy_id, task, plan.to_string()],
            evaluation_row,
        )
        .map_err(&err)
    }

    /// Ends evaluation `id` with `status`, why it failed, and its report.
    pub fn finish_evaluation(
        &self,
        id: i64,
        status: &str,
        failure: Option<&str>,
        report: Option<&serde_json::Value>,
    ) -> Result<EvaluationRow> {
        self.lock()
            .execute(
                "UPDATE evaluations SET status = ?2, failure = ?3, report = ?4,
                 finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1",
                params![id, status, failure, report.map(|r| r.to_string())],
            )
            .map_err(sql_error(&self.path))?;
        self.evaluation(id)
    }

    /// Evaluation `id`.
    pub fn evaluation(&self, id: i64) -> Result<EvaluationRow> {
        self.lock()
            .query_row(
                &format!("SELECT {EVALUATION_COLUMNS} FROM evaluations WHERE id = ?1"),
                [id],
                evaluation_row,
            )
            .optional()
            .map_err(sql_error(&self.path))?
            .ok_or_else(|| StoreError::NotFound {
                what: "evaluation",
                name: id.to_string(),
            })
    }

    /// Every evaluation, oldest first.
    pub fn evaluations(&self) -> Result<Vec<EvaluationRow>> {
        self.query_all(
            &format!("SELECT {EVALUATION_COLUMNS} FROM evaluations ORDER BY id"),
            [],
            evaluation_row,
        )
    }

    /// Marks evaluations still running (the studio stopped under them) interrupted.
    pub(super) fn interrupt_running_evaluations(&self) -> Result<Vec<i64>> {
        self.query_all(
            "UPDATE evaluations SET status = 'interrupted',
                 failure = 'the studio stopped while it ran'
                 WHERE status = 'running' RETURNING id",
            [],
            |r| r.get(0),
        )
    }

    /// Marks executions still running (the studio stopped under them) interrupted.
    pub(super) fn interrupt_running_executions(&self) -> Result<Vec<i64>> {
        self.query_all(
            "UPDATE executions SET status = 'interrupted',
                 failure = 'the studio stopped while it ran'
                 WHERE status = 'running' RETURNING id",
            [],
            |r| r.get(0),
        )
    }

    /// The policy version `id`.
    pub fn policy_version(&self, id: i64) -> Result<PolicyVersion> {
        self.lock()
            .query_row(
                &format!("SELECT {POLICY_COLUMNS} FROM policies WHERE id = ?1"),
                [id],
                policy_row,
            )
            .optional()
            .map_err(sql_error(&self.path))?
            .ok_or_else(|| StoreError::NotFound {
                what: "policy version",
                name: id.to_string(),
            })
    }

    /// Policy versions, oldest first; of one name when `name` is given.
    pub fn policy_versions(&self, name: Option<&str>) -> Result<Vec<PolicyVersion>> {
        self.query_all(
            &format!(
                "SELECT {POLICY_COLUMNS} FROM policies WHERE ?1 IS NULL OR name = ?1 ORDER BY id"
            ),
            [name],
            policy_row,
        )
    }

    pub(super) fn add_policy_version(
        &self,
        root: &Path,
        new: NewPolicyVersion<'_>,
    ) -> Result<PolicyVersion> {
        let err = sql_error(&self.path);
        let mut conn = self.lock();
        // IMMEDIATE: the write lock from the start, so the version number read is the one
        // inserted.
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(&err)?;
        let row = self.insert_policy_version(&tx, root, new)?;
        tx.commit().map_err(&err)?;
        Ok(row)
    }

    /// Accepts the correction recorded for request `id`: the policy version `new` (made from
    /// it) stored and the request marked `accepted` with it, together; refused unless the
    /// request is `recorded`. Returns both rows.
    pub(super) fn accept_correction(
        &self,
        root: &Path,
        id: i64,
        new: NewPolicyVersion<'_>,
    ) -> Result<(PolicyVersion, CorrectionRow)> {
        let err = sql_error(&self.path);
        let mut conn = self.lock();
        let tx = conn
            .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
            .map_err(&err)?;
        let status: Option<String> = tx
            .query_row(
                "SELECT status FROM correction_requests WHERE id = ?1",
                [id],
                |r| r.get(0),
            )
            .optional()
            .map_err(&err)?;
        match status.as_deref() {
            None => {
                return Err(StoreError::NotFound {
                    what: "correction request",
                    name: id.to_string(),
                });
            }
            Some("recorded") => {}
            Some(other) => {
                return Err(StoreError::Conflict(format!(
                    "correction request {id} is {other}, not recorded"
                )));
            }
        }
        let version = self.insert_policy_version(&tx, root, new)?;
        tx.execute(
            "UPDATE correction_requests SET status = 'accepted', policy_id = ?2 WHERE id = ?1",
            params![id, version.id],
        )
        .map_err(&err)?;
        let row = tx
            .query_row(
                &format!("SELECT {CORRECTION_COLUMNS} FROM correction_requests WHERE id = ?1"),
                [id],
                correction_row,
            )
            .map_err(&err)?;
        tx.commit().map_err(&err)?;
        Ok((version, row))
    }

    /// Inserts a policy version inside `tx`: its file written atomically first.
    fn insert_policy_version(
        &self,
        tx: &rusqlite::Transaction<'_>,
        root: &Path,
        new: NewPolicyVersion<'_>,
    ) -> Result<PolicyVersion> {
        let err = sql_error(&self.path);
        if new.reason.trim().is_empty() || new.author.trim().is_empty() {
            return Err(StoreError::Invalid(
                "a policy version needs a reason and an author".into(),
            ));
        }
        // The parent's (name, version), when it has one.
        let parent: Option<(String, i64)> = match new.parent_id {
            None => None,
            Some(id) => Some(
                tx.query_row(
                    "SELECT name, version FROM policies WHERE id = ?1",
                    [id],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .optional()
                .map_err(&err)?
                .ok_or_else(|| StoreError::NotFound {
                    what: "parent policy version",
                    name: id.to_string(),
                })?,
            ),
        };
        let version: i64 = tx
            .query_row(
                "SELECT COALESCE(MAX(version), 0) + 1 FROM policies WHERE name = ?1",
                [new.name],
                |r| r.get(0),
            )
            .map_err(&err)?;
        // The file says which version it is, as the catalogue does.
        let mut graph = new.policy.clone();
        graph.version = version as u64;
        graph.parent_version = parent
            .filter(|(name, _)| name == new.name)
            .map(|(_, v)| v as u64);
        let json = graph.to_json();
        let sha256: String = Sha256::digest(json.as_bytes())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        let file = format!("policies/{}-v{version}.json", new.name);
        let path = root.join(&file);
        // A file of this version with no row is what a crash between writing and committing
        // leaves: nothing refers to it, so it is replaced.
        if path.exists() {
            std::fs::remove_file(&path).map_err(io_error(&path))?;
        }
        write_atomically(&path, json.as_bytes())?;
        let id = tx
            .query_row(
                "INSERT INTO policies (name, version, parent_id, reason, author, file, sha256)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7) RETURNING id",
                params![
                    new.name,
                    version,
                    new.parent_id,
                    new.reason,
                    new.author,
                    file,
                    sha256
                ],
                |r| r.get::<_, i64>(0),
            )
            .map_err(&err)?;
        tx.query_row(
            &format!("SELECT {POLICY_COLUMNS} FROM policies WHERE id = ?1"),
            [id],
            policy_row,
        )
        .map_err(&err)
    }
}
