//! Writes a recording while it happens.

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use robot_bridge::{CellEvent, Sample};
use serde::Serialize;

use super::error::RecordingError;
use super::schemas::{self, topic};
use super::tail::TailWriter;

/// How a recording is written.
#[derive(Debug, Clone)]
pub struct RecorderOptions {
    /// Close the chunk and flush to disk at least this often (wall time).
    pub flush_interval: Duration,
    /// Also flush after this many ticks (tests use it to place flushes exactly).
    pub flush_every_ticks: Option<u64>,
    /// Free-form metadata stored in the file (scene, profile, task, kind of recording).
    pub metadata: BTreeMap<String, String>,
    /// Replace a file that exists (the CLI's `--record`); false: refuse it, atomically with
    /// the file's creation (two starts under one name cannot both write it).
    pub overwrite: bool,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions {
            flush_interval: Duration::from_secs(1),
            flush_every_ticks: None,
            metadata: BTreeMap::new(),
            overwrite: true,
        }
    }
}

impl RecorderOptions {
    /// The default options with the given metadata (key, value) pairs.
    pub fn with_metadata<K: Into<String>>(pairs: impl IntoIterator<Item = (K, String)>) -> Self {
        RecorderOptions {
            metadata: pairs.into_iter().map(|(k, v)| (k.into(), v)).collect(),
            ..RecorderOptions::default()
        }
    }
}

struct Channels {
    pose: u16,
    tf: u16,
    joints: u16,
    wrench: u16,
    gripper: u16,
    setpoint: u16,
    events: u16,
    log: u16,
}

/// An MCAP recording being written. Not for the 1 kHz tick: it runs on a consumer of the
/// telemetry ring.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<TailWriter>,
    channels: Channels,
    options: RecorderOptions,
    last_flush: Instant,
    ticks_since_flush: u64,
    samples: u64,
    events: u64,
    sequence: u32,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("samples", &self.samples)
            .finish()
    }
}

fn mcap_err(path: &Path, e: mcap::McapError) -> RecordingError {
    RecordingError::Mcap {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn ns(time_secs: f64) -> u64 {
    (time_secs.max(0.0) * 1e9).round() as u64
}

impl Recorder {
    /// Creates the file and writes the header, schemas and channels.
    pub fn create(path: &Path, options: RecorderOptions) -> Result<Self, RecordingError> {
        let file = if options.overwrite {
            File::create(path)
        } else {
            File::options().write(true).create_new(true).open(path)
        }
        .map_err(|source| match source.kind() {
            std::io::ErrorKind::AlreadyExists => RecordingError::Exists {
                path: path.display().to_string(),
            },
            _ => RecordingError::Io {
                path: path.display().to_string(),
                source,
            },
        })?;
        let mut writer = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("ec-studio ", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(4 * 1024 * 1024))
            .create(TailWriter::new(file))
            .map_err(|e| mcap_err(path, e))?;
        let mut chan = |topic: &str, schema: &str| -> Result<u16, RecordingError> {
            let sid = writer
                .add_schema(
                    schema,
                    "jsonschema",
                    schemas::json_schema(schema).as_bytes(),
                )
                .map_err(|e| mcap_err(path, e))?;
            writer
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| mcap_err(path, e))
        };
        let channels = Channels {
            pose: chan(topic::EE_POSE, "foxglove.PoseInFrame")?,
            tf: chan(topic::TF, "foxglove.FrameTransform")?,
            joints: chan(topic::JOINT_STATES, "ecstudio.JointState")?,
            wrench: chan(topic::WRENCH, "ecstudio.Wrench")?,
            gripper: chan(topic::GRIPPER, "ecstudio.Gripper")?,
            setpoint: chan(topic::SETPOINT, "ecstudio.ControllerSetpoint")?,
            events: chan(topic::EVENTS, "ecstudio.CellEvent")?,
            log: chan(topic::LOG, "foxglove.Log")?,
        };
        if !options.metadata.is_empty() {
            writer
                .write_metadata(&Metadata {
                    name: "ecstudio".into(),
                    metadata: options.metadata.clone(),
                })
                .map_err(|e| mcap_err(path, e))?;
        }
        let mut rec = Recorder {
            path: path.to_path_buf(),
            writer,
            channels,
            options,
            last_flush: Instant::now(),
            ticks_since_flush: 0,
            samples: 0,
            events: 0,
            sequence: 0,
            buf: Vec::with_capacity(1024),
        };
        rec.flush()?;
        Ok(rec)
    }

    /// Where the file is.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Ticks written so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Events written so far.
    pub fn events(&self) -> u64 {
        self.events
    }

    fn put<T: Serialize>(
        &mut self,
        channel_id: u16,
        log_time: u64,
        msg: &T,
    ) -> Result<(), RecordingError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|e| RecordingError::Mcap {
            path: self.path.display().to_string(),
            reason: e.to_string(),
        })?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| mcap_err(&self.path, e))
    }

    /// Writes one tick: pose, transform, joints, wrench, gripper, controller setpoint.
    pub fn write_sample(&mut self, s: &Sample) -> Result<(), RecordingError> {
        let st = &s.state;
        let t = ns(st.time_secs);
        let stamp = schemas::Time::from_ns(t);
        let pose = to_pose(&st.base_from_ee);
        self.put(
            self.channels.pose,
            t,
            &schemas::PoseInFrame {
                timestamp: stamp,
                frame_id: "base".into(),
                pose,
            },
        )?;
        self.put(
            self.channels.tf,
            t,
            &schemas::FrameTransform {
                timestamp: stamp,
                parent_frame_id: "base".into(),
                child_frame_id: "ee".into(),
                translation: pose.position,
                rotation: pose.orientation,
            },
        )?;
        self.put(
            self.channels.joints,
            t,
            &schemas::JointState {
                time_secs: st.time_secs,
                tick: s.tick,
                q: st.q,
                dq: st.dq,
                tau_cmd: st.tau_cmd,
                compute_ns: s.compute_ns,
                overrun: s.overrun,
            },
        )?;
        self.put(
            self.channels.wrench,
            t,
            &schemas::Wrench {
                time_secs: st.time_secs,
                wrench_ee: st.wrench_ee,
                wrench_base: st.wrench_base,
            },
        )?;
        self.put(
            self.channels.gripper,
            t,
            &schemas::Gripper {
                time_secs: st.time_secs,
                opening_m: st.gripper.opening_m,
                g: st.gripper.g,
                command_g: st.gripper.command_g,
                state: st.gripper.state,
            },
        )?;
        self.put(
            self.channels.setpoint,
            t,
            &schemas::ControllerSetpoint {
                time_secs: st.time_secs,
                mode: st.mode,
                goal: to_pose(&st.base_from_goal),
                desired: to_pose(&st.base_from_desired),
            },
        )?;
        self.samples += 1;
        self.ticks_since_flush += 1;
        self.flush_if_due()
    }

    /// Writes a cell event, and the same as a human-readable log line.
    pub fn write_event(&mut self, e: &CellEvent) -> Result<(), RecordingError> {
        let t = ns(e.time_secs);
        self.put(self.channels.events, t, e)?;
        let (level, message) = (e.kind.level(), e.kind.to_string());
        self.put(
            self.channels.log,
            t,
            &schemas::Log {
                timestamp: schemas::Time::from_ns(t),
                level,
                message,
                name: "cell".into(),
                file: String::new(),
                line: 0,
            },
        )?;
        self.events += 1;
        Ok(())
    }

    /// Writes a log line from another part of the studio (the executor's events), at robot
    /// time `time_secs`.
    pub fn write_log(
        &mut self,
        time_secs: f64,
        name: &str,
        message: String,
    ) -> Result<(), RecordingError> {
        let t = ns(time_secs);
        self.put(
            self.channels.log,
            t,
            &schemas::Log {
                timestamp: schemas::Time::from_ns(t),
                level: 2,
                message,
                name: name.into(),
                file: String::new(),
                line: 0,
            },
        )
    }

    fn flush_if_due(&mut self) -> Result<(), RecordingError> {
        let by_ticks = self
            .options
            .flush_every_ticks
            .is_some_and(|n| self.ticks_since_flush >= n);
        if by_ticks || self.last_flush.elapsed() >= self.options.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file: everything so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordingError> {
        self.writer.flush().map_err(|e| mcap_err(&self.path, e))?;
        self.last_flush = Instant::now();
        self.ticks_since_flush = 0;
        Ok(())
    }

    /// Writes the summary and footer (over the provisional end) and closes the file.
    pub fn finish(self) -> Result<PathBuf, RecordingError> {
        let Recorder {
            mut writer, path, ..
        } = self;
        writer.finish().map_err(|e| mcap_err(&path, e))?;
        writer
            .into_inner()
            .close()
            .map_err(|source| RecordingError::Io {
                path: path.display().to_string(),
                source,
            })?;
        Ok(path)
    }
}

fn to_pose(p: &nalgebra::Isometry3<f64>) -> schemas::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    schemas::Pose {
        position: schemas::Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        orientation: schemas::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}
