//! Reads a recording back into the demonstration data model.
//!
//! Streams messages from the start of the file without needing the summary, so a file cut
//! short mid-chunk reads back up to its last complete chunk (its last flush), and says so.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use lfd::{DemoEvent, Demonstration, Waypoint};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use super::error::RecordingError;
use super::schemas::{self, topic};

/// What a recording holds.
#[derive(Debug, Clone)]
pub struct Readout {
    /// The demonstration: one waypoint per `/ee_pose` message.
    pub demonstration: Demonstration,
    /// Messages read per topic.
    pub messages_per_topic: BTreeMap<String, usize>,
    /// Metadata records (name → key → value).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Why reading stopped early, when the file is truncated or damaged after some point.
    pub truncated: Option<String>,
}

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Reads the file at `path`.
pub fn read_recording(path: &Path) -> Result<Readout, RecordingError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: name.clone(),
        source,
    })?;
    if !bytes.starts_with(MCAP_MAGIC) {
        return Err(RecordingError::Mcap {
            path: name,
            reason: "the file does not start with the MCAP magic".into(),
        });
    }
    let stream = mcap::MessageStream::new_with_options(
        &bytes,
        enumset::enum_set!(mcap::read::Options::IgnoreEndMagic),
    )
    .map_err(|e| RecordingError::Mcap {
        path: name.clone(),
        reason: e.to_string(),
    })?;

    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut waypoints: Vec<Waypoint> = Vec::new();
    let mut by_time: HashMap<u64, usize> = HashMap::new();
    let mut pending_wrench: HashMap<u64, schemas::Wrench> = HashMap::new();
    let mut pending_gripper: HashMap<u64, schemas::Gripper> = HashMap::new();
    let mut pending_joints: HashMap<u64, schemas::JointState> = HashMap::new();
    let mut events = Vec::new();
    let mut truncated = None;
    for item in stream {
        let msg = match item {
            Ok(m) => m,
            Err(e) => {
                truncated = Some(e.to_string());
                break;
            }
        };
        let topic_name = msg.channel.topic.as_str();
        let index = *counts
            .entry(topic_name.to_string())
            .and_modify(|c| *c += 1)
            .or_insert(1)
            - 1;
        let bad = |reason: String| RecordingError::BadMessage {
            path: name.clone(),
            topic: topic_name.to_string(),
            index,
            reason,
        };
        let t = msg.log_time;
        match topic_name {
            topic::EE_POSE => {
                let p: schemas::PoseInFrame =
                    serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
                let o = p.pose.orientation;
                let pose = Isometry3::from_parts(
                    Translation3::new(p.pose.position.x, p.pose.position.y, p.pose.position.z),
                    UnitQuaternion::from_quaternion(Quaternion::new(o.w, o.x, o.y, o.z)),
                );
                let mut w = Waypoint {
                    time_secs: t as f64 * 1e-9,
                    base_from_ee: pose,
                    wrench_ee: [0.0; 6],
                    wrench_base: [0.0; 6],
                    gripper_g: 0.0,
                    q: [0.0; 7],
                    dq: [0.0; 7],
                };
                if let Some(x) = pending_wrench.remove(&t) {
                    w.wrench_ee = x.wrench_ee;
                    w.wrench_base = x.wrench_base;
                }
                if let Some(x) = pending_gripper.remove(&t) {
                    w.gripper_g = x.g;
                }
                if let Some(x) = pending_joints.remove(&t) {
                    w.q = x.q;
                    w.dq = x.dq;
                }
                by_time.insert(t, waypoints.len());
                waypoints.push(w);
            }
            topic::WRENCH => {
                let x: schemas::Wrench =
                    serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
                match by_time.get(&t) {
                    Some(&i) => {
                        waypoints[i].wrench_ee = x.wrench_ee;
                        waypoints[i].wrench_base = x.wrench_base;
                    }
                    None => {
                        pending_wrench.insert(t, x);
                    }
                }
            }
            topic::GRIPPER => {
                let x: schemas::Gripper =
                    serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
                match by_time.get(&t) {
                    Some(&i) => waypoints[i].gripper_g = x.g,
                    None => {
                        pending_gripper.insert(t, x);
                    }
                }
            }
            topic::JOINT_STATES => {
                let x: schemas::JointState =
                    serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
                match by_time.get(&t) {
                    Some(&i) => {
                        waypoints[i].q = x.q;
                        waypoints[i].dq = x.dq;
                    }
                    None => {
                        pending_joints.insert(t, x);
                    }
                }
            }
            topic::EVENTS => {
                let v: serde_json::Value =
                    serde_json::from_slice(&msg.data).map_err(|e| bad(e.to_string()))?;
                let kind = v
                    .pointer("/kind/event")
                    .and_then(|k| k.as_str())
                    .unwrap_or("unknown")
                    .to_string();
                events.push(DemoEvent {
                    time_secs: t as f64 * 1e-9,
                    kind,
                    detail: v.to_string(),
                });
            }
            _ => {}
        }
    }
    if !counts.contains_key(topic::EE_POSE) && truncated.is_none() {
        return Err(RecordingError::MissingChannel {
            path: name,
            topic: topic::EE_POSE,
        });
    }
    if truncated.is_none() && bytes.ends_with(&super::tail::PROVISIONAL_END) {
        // Complete up to a flush, but the writer never finished it (killed, or the machine
        // went down): say so, as for a file cut short.
        truncated = Some(
            "the recording was interrupted: it ends at its last flush, without its summary".into(),
        );
    }
    let metadata = read_metadata(&bytes);
    Ok(Readout {
        demonstration: Demonstration { waypoints, events },
        messages_per_topic: counts,
        metadata,
        truncated,
    })
}

fn read_metadata(bytes: &[u8]) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    let Ok(records) = mcap::read::LinearReader::new_with_options(
        bytes,
        enumset::enum_set!(mcap::read::Options::IgnoreEndMagic),
    ) else {
        return out;
    };
    for r in records {
        match r {
            Ok(mcap::records::Record::Metadata(m)) => {
                out.insert(m.name.clone(), m.metadata.clone());
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    out
}
