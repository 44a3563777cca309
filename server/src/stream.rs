//! The studio's stream: typed, versioned messages to every connected client
//! (`/api/v1/stream`, a WebSocket).
//!
//! - **Events** — cell events (stops, recoveries, mode changes), job changes (started,
//!   progress, ended with their result), correction requests, new policy versions — carry a
//!   sequence number and are kept in a bounded history, so a client that reconnects asks for
//!   what it missed (`?since=SEQ`). An event is never dropped for a slow client: a client so
//!   far behind that its queue holds [`MAX_QUEUED_EVENTS`] events is disconnected instead,
//!   and reconnects from its last sequence number.
//! - **Telemetry** — pose, wrench, gripper, mode, the active job — at most [`TELEMETRY_HZ`],
//!   not sequenced and never replayed: a slow client's queue drops its oldest telemetry.
//!
//! The hub is fed by feeder tasks that read the session's taps and jobs; nothing here is on
//! the loop's side, so no client can slow the robot.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::Serialize;
use tokio::sync::Notify;

use crate::session::{JobInfo, JobMark, Live, Session};

/// The stream's message format version.
pub const STREAM_VERSION: u32 = 1;
/// Telemetry messages per second, at most.
pub const TELEMETRY_HZ: f64 = 60.0;
/// Events kept for clients that reconnect (fewer than a queue holds, so a replay fits).
pub const HISTORY: usize = 4_000;
/// Telemetry a client's queue holds before dropping its oldest.
pub const MAX_QUEUED_TELEMETRY: usize = 120;
/// Events a client's queue may hold before the client is disconnected.
pub const MAX_QUEUED_EVENTS: usize = 5_000;

/// One message (JSON: `{"v":1,"type":…,…}`).
#[derive(Debug, Clone, Serialize)]
pub struct Message {
    /// Format version ([`STREAM_VERSION`]).
    pub v: u32,
    /// Events: the sequence number (from 1). Telemetry: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seq: Option<u64>,
    /// Wall-clock time it was published, ms since the Unix epoch (latency measurements).
    pub sent_ms: f64,
    #[serde(flatten)]
    pub body: Body,
    /// The message as sent: serialised once when published, not once per client.
    #[serde(skip)]
    pub json: String,
}

impl Message {
    fn new(seq: Option<u64>, body: Body) -> Arc<Message> {
        let mut m = Message {
            v: STREAM_VERSION,
            seq,
            sent_ms: now_ms(),
            body,
            json: String::new(),
        };
        m.json = serde_json::to_string(&m).unwrap_or_default();
        Arc::new(m)
    }
}

/// What a message says.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Body {
    /// The robot now.
    Telemetry {
        time_secs: f64,
        mode: Option<robot_bridge::ControlMode>,
        ee_position_m: [f64; 3],
        ee_orientation_xyzw: [f64; 4],
        wrench_ee: [f64; 6],
        gripper_g: f64,
        job: Option<u64>,
    },
    /// A cell event (the same as `/api/v1/events`).
    Event {
        id: u64,
        event: robot_bridge::CellEvent,
        text: String,
    },
    /// A job started, moved on or ended.
    Job { job: JobInfo },
    /// An execution asked for a correction.
    CorrectionRequest { request: serde_json::Value },
    /// A new policy version was stored.
    Policy { policy: serde_json::Value },
    /// An evaluation started, moved on by a trial, or ended (with its report).
    Evaluation { evaluation: serde_json::Value },
    /// Who holds control of the robot changed, or someone asked for it.
    Control {
        holder: Option<String>,
        requested_by: Option<String>,
    },
    /// The client asked for events older than the history keeps.
    Gap { oldest_kept: u64 },
}

impl Body {
    fn is_telemetry(&self) -> bool {
        matches!(self, Body::Telemetry { .. })
    }
}

fn now_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

/// One client's queue.
#[derive(Debug, Default)]
pub struct ClientQueue {
    inner: Mutex<QueueInner>,
    notify: Notify,
}

#[derive(Debug, Default)]
struct QueueInner {
    items: VecDeque<Arc<Message>>,
    telemetry: usize,
    dropped_telemetry: u64,
    /// Too far behind on events: to be disconnected.
    overflowed: bool,
}

impl ClientQueue {
    fn push(&self, m: Arc<Message>) {
        let mut q = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        if m.body.is_telemetry() {
            if q.telemetry >= MAX_QUEUED_TELEMETRY
                && let Some(i) = q.items.iter().position(|x| x.body.is_telemetry())
            {
                q.items.remove(i);
                q.telemetry -= 1;
                q.dropped_telemetry += 1;
            }
            q.telemetry += 1;
        } else if q.items.len() - q.telemetry >= MAX_QUEUED_EVENTS {
            q.overflowed = true;
        }
        q.items.push_back(m);
        drop(q);
        self.notify.notify_one();
    }

    /// The next message, waiting for one; None when the client fell too far behind.
    pub async fn pop(&self) -> Option<Arc<Message>> {
        loop {
            {
                let mut q = self.inner.lock().unwrap_or_else(|p| p.into_inner());
                if q.overflowed {
                    return None;
                }
                if let Some(m) = q.items.pop_front() {
                    if m.body.is_telemetry() {
                        q.telemetry -= 1;
                    }
                    return Some(m);
                }
            }
            self.notify.notified().await;
        }
    }

    /// Telemetry dropped for this client so far.
    pub fn dropped_telemetry(&self) -> u64 {
        self.inner
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .dropped_telemetry
    }
}

#[derive(Debug, Default)]
struct HubInner {
    next_seq: u64,
    history: VecDeque<Arc<Message>>,
    clients: Vec<std::sync::Weak<ClientQueue>>,
}

/// The stream's hub: publishes to every client, keeps the event history.
#[derive(Debug, Default)]
pub struct Hub {
    inner: Mutex<HubInner>,
}

impl Hub {
    fn lock(&self) -> std::sync::MutexGuard<'_, HubInner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Publishes `body` to every client (an event is numbered and kept).
    pub fn publish(&self, body: Body) {
        let mut h = self.lock();
        let seq = if body.is_telemetry() {
            None
        } else {
            h.next_seq += 1;
            Some(h.next_seq)
        };
        let m = Message::new(seq, body);
        if seq.is_some() {
            h.history.push_back(Arc::clone(&m));
            if h.history.len() > HISTORY {
                h.history.pop_front();
            }
        }
        h.clients.retain(|c| c.strong_count() > 0);
        for c in h.clients.iter().filter_map(std::sync::Weak::upgrade) {
            c.push(Arc::clone(&m));
        }
    }

    /// A new client, given the events after `since` first (a `Gap` first when some are no
    /// longer kept).
    pub fn subscribe(&self, since: Option<u64>) -> Arc<ClientQueue> {
        let q = Arc::new(ClientQueue::default());
        let mut h = self.lock();
        if let Some(since) = since {
            let oldest = h
                .history
                .front()
                .and_then(|m| m.seq)
                .unwrap_or(h.next_seq + 1);
            if since + 1 < oldest {
                q.push(Message::new(
                    None,
                    Body::Gap {
                        oldest_kept: oldest,
                    },
                ));
            }
            for m in h
                .history
                .iter()
                .filter(|m| m.seq.is_some_and(|s| s > since))
            {
                q.push(Arc::clone(m));
            }
        }
        h.clients.push(Arc::downgrade(&q));
        q
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        let mut h = self.lock();
        h.clients.retain(|c| c.strong_count() > 0);
        h.clients.len()
    }

    /// The last sequence number published.
    pub fn last_seq(&self) -> u64 {
        self.lock().next_seq
    }
}

/// Starts the feeder tasks on the current runtime: telemetry at [`TELEMETRY_HZ`], cell
/// events, job changes (and the correction requests and policy versions their results hold).
pub fn spawn_feeders(hub: Arc<Hub>, session: Arc<Session<Live>>) {
    let (h, s) = (Arc::clone(&hub), Arc::clone(&session));
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / TELEMETRY_HZ));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut last_time = f64::NAN;
        loop {
            tick.tick().await;
            let Some(x) = s.latest() else { continue };
            let st = x.state;
            if st.time_secs == last_time || h.clients() == 0 {
                continue;
            }
            last_time = st.time_secs;
            let t = st.base_from_ee.translation.vector;
            let r = st.base_from_ee.rotation.quaternion();
            h.publish(Body::Telemetry {
                time_secs: st.time_secs,
                mode: Some(st.mode),
                ee_position_m: [t.x, t.y, t.z],
                ee_orientation_xyzw: [r.i, r.j, r.k, r.w],
                wrench_ee: st.wrench_ee,
                gripper_g: st.gripper.g,
                job: s
                    .job_marks()
                    .iter()
                    .rev()
                    .find(|j| !j.state.is_final())
                    .map(|j| j.id),
            });
        }
    });
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        let mut next_event = 0u64;
        let mut seen: Vec<JobMark> = Vec::new();
        loop {
            tick.tick().await;
            for (id, event) in session.events_since(next_event) {
                next_event = id + 1;
                hub.publish(Body::Event {
                    id,
                    text: event.kind.to_string(),
                    event,
                });
            }
            // Marks first (cheap); a job's whole info only when its mark changed.
            for mark in session.job_marks() {
                if seen.contains(&mark) {
                    continue;
                }
                let Some(job) = session.job(mark.id) else {
                    continue;
                };
                seen.retain(|k| k.id != mark.id);
                seen.push(mark);
                if job.state.is_final()
                    && let Some(result) = &job.result
                {
                    if let Some(r) = result.get("correction_request").filter(|r| !r.is_null()) {
                        hub.publish(Body::CorrectionRequest { request: r.clone() });
                    }
                    if let Some(p) = result.get("policy") {
                        hub.publish(Body::Policy { policy: p.clone() });
                    }
                }
                hub.publish(Body::Job { job });
            }
        }
    });
}

/// Starts the feeder of evaluation messages: one when an evaluation starts, after each of its
/// trials, and when it ends (its catalogue row with the report).
pub fn spawn_evaluation_feeder(hub: Arc<Hub>, studio: Arc<crate::studio::Studio>) {
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_millis(200));
        let mut last: Option<(i64, u32)> = None;
        // Evaluations that stopped running whose row did not say how they ended yet (the run
        // leaves the running slot and its row is written just after): published once it does.
        let mut ending: Vec<i64> = Vec::new();
        let publish = |e: &crate::studio::EvaluationInfo| match serde_json::to_value(e) {
            Ok(evaluation) => hub.publish(Body::Evaluation { evaluation }),
            Err(err) => tracing::warn!("evaluation {} as JSON: {err}", e.row.id),
        };
        loop {
            tick.tick().await;
            let now = studio.running_evaluation();
            if now != last {
                if let Some((id, _)) = last
                    && now.map(|(n, _)| n) != Some(id)
                {
                    ending.push(id);
                }
                if let Some((id, _)) = now {
                    match studio.evaluation(id) {
                        Ok(e) => publish(&e),
                        Err(e) => tracing::warn!("evaluation {id}: {e}"),
                    }
                }
                last = now;
            }
            ending.retain(|&id| match studio.evaluation(id) {
                Ok(e) if e.row.status != "running" => {
                    publish(&e);
                    false
                }
                Ok(_) => true,
                Err(e) => {
                    tracing::warn!("evaluation {id}: {e}");
                    false
                }
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn telemetry(t: f64) -> Body {
        Body::Telemetry {
            time_secs: t,
            mode: None,
            ee_position_m: [0.0; 3],
            ee_orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            wrench_ee: [0.0; 6],
            gripper_g: 0.0,
            job: None,
        }
    }

    fn gap(n: u64) -> Body {
        Body::Gap { oldest_kept: n }
    }

    #[tokio::test]
    async fn a_slow_client_loses_old_telemetry_never_an_event() {
        let hub = Hub::default();
        let q = hub.subscribe(None);
        hub.publish(gap(0));
        for i in 0..(MAX_QUEUED_TELEMETRY * 3) {
            hub.publish(telemetry(i as f64));
        }
        hub.publish(gap(1));
        let mut events = 0;
        let mut tele = Vec::new();
        while let Some(m) = {
            let empty = q.inner.lock().expect("lock").items.is_empty();
            if empty { None } else { q.pop().await }
        } {
            match m.body {
                Body::Telemetry { time_secs, .. } => tele.push(time_secs),
                _ => events += 1,
            }
        }
        assert_eq!(events, 2, "both events arrive");
        assert_eq!(tele.len(), MAX_QUEUED_TELEMETRY);
        // The newest telemetry is kept, in order.
        assert_eq!(
            tele.last().copied(),
            Some((MAX_QUEUED_TELEMETRY * 3 - 1) as f64)
        );
        assert!(tele.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(q.dropped_telemetry(), (MAX_QUEUED_TELEMETRY * 2) as u64);
    }

    #[tokio::test]
    async fn a_reconnecting_client_gets_what_it_missed_and_a_gap_past_the_history() {
        let hub = Hub::default();
        for i in 0..5 {
            hub.publish(gap(i));
        }
        let q = hub.subscribe(Some(3));
        let m = q.pop().await.expect("a message");
        assert_eq!(m.seq, Some(4));
        let m = q.pop().await.expect("a message");
        assert_eq!(m.seq, Some(5));
        for i in 0..(HISTORY as u64 + 10) {
            hub.publish(gap(i));
        }
        let late = hub.subscribe(Some(2));
        let first = late.pop().await.expect("a message");
        assert!(matches!(first.body, Body::Gap { .. }), "{first:?}");
        let next = late.pop().await.expect("a message");
        assert_eq!(next.seq, Some(hub.last_seq() - HISTORY as u64 + 1));
    }

    #[tokio::test]
    async fn a_client_too_far_behind_on_events_is_disconnected() {
        let hub = Hub::default();
        let q = hub.subscribe(None);
        for i in 0..=(MAX_QUEUED_EVENTS as u64) {
            hub.publish(gap(i));
        }
        assert!(
            q.pop().await.is_none(),
            "disconnected, to reconnect from its seq"
        );
    }
}
