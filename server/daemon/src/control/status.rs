//! The `status` result: one telemetry [`Reading`] (the engine's snapshot plus the listeners'
//! counters) in the control protocol's [`Status`] shape.

use motiond_protocol::control::{
    DriverStatus, FaultInfo, FeltCue, HostStatus, LoopStatus, Percentiles, Status, Transition,
};
use serde_json::{Map, Value};

use motiond_engine::{Quantiles, Reason};

use crate::telemetry::Reading;

fn percentiles(q: &Quantiles) -> Percentiles {
    Percentiles {
        p50: q.p50_us,
        p99: q.p99_us,
        max: q.max_us,
        p999: Some(q.p999_us),
    }
}

/// The status of the daemon.
pub fn build(reading: &Reading) -> Status {
    let (snap, host, driver) = (&reading.snapshot, &reading.host, &reading.driver);
    let at = |tick: u64| tick as f64 / snap.rate_hz;
    let fault = snap.fault.map(|cause| FaultInfo {
        kind: cause.code().to_owned(),
        message: cause.to_string(),
        at_s: snap
            .transitions
            .iter()
            .rev()
            .find(|t| t.reason == Reason::Fault(cause))
            .map(|t| at(t.tick)),
    });
    let transitions = snap
        .transitions
        .iter()
        .map(|t| Transition {
            at_s: at(t.tick),
            from: t.from,
            to: t.to,
            reason: t.reason.to_string(),
        })
        .collect();
    let stats = &snap.stats;
    let extra = extra_keys(reading);
    Status {
        state: snap.state,
        fault,
        host: HostStatus {
            accepted: host.accepted,
            rejected: host.rejected,
            last_age_ms: snap.host_age_ms,
            rejected_by_kind: host.rejected_by_kind.clone(),
            skipped: host.skipped,
            lost: !snap.host_live,
            format: host.last_format,
        },
        loop_: LoopStatus {
            rate_hz: snap.rate_hz,
            lateness_us: percentiles(&stats.lateness),
            overruns: stats.overruns,
            compute_us: Some(percentiles(&stats.compute)),
            ticks: stats.ticks,
            skipped_ticks: stats.skipped,
        },
        pose_cmd: snap.pose_cmd,
        pose_meas: snap.pose_meas,
        lengths_cmd: snap.lengths_cmd,
        lengths_meas: snap.lengths_meas,
        driver: Some(DriverStatus {
            feedback_age_ms: snap.feedback_age_ms,
            status_bits: driver.status_bits,
            fault_bits: driver.fault_bits,
            sequence_echo: driver.sequence_echo,
            rejected: driver.rejected,
        }),
        latency_us: (stats.latency.count > 0).then(|| percentiles(&stats.latency)),
        felt_cue: Some(FeltCue {
            aircraft_specific_force_mps2: snap.aircraft_force_mps2,
            cab_specific_force_mps2: snap.felt_mps2,
            aircraft_rates_radps: snap.aircraft_rates_radps,
            cab_rates_radps: snap.cab_rates_radps,
        }),
        transitions,
        uptime_s: reading.uptime_s,
        extra,
    }
}

/// The status keys beyond the protocol's typed ones (`extra`).
fn extra_keys(reading: &Reading) -> Map<String, Value> {
    let (snap, driver) = (&reading.snapshot, &reading.driver);
    let stats = &snap.stats;
    let mut extra = Map::new();
    extra.insert("cue_gain".into(), Value::from(snap.cue_gain));
    extra.insert("limited_ticks".into(), Value::from(snap.limited_ticks));
    extra.insert("send_failures".into(), Value::from(snap.send_failures));
    extra.insert("record_dropped".into(), Value::from(snap.record_dropped));
    extra.insert("caught_up_ticks".into(), Value::from(stats.caught_up));
    extra.insert("tick".into(), Value::from(snap.tick));
    // Issue 12 item 1: the limiter's ticks, ordinary (0 on a realistic flight) and inside
    // the window after a start or a stall (`motiond_engine::limiter_activity`).
    extra.insert(
        "limiter_acted_ticks".into(),
        Value::from(snap.limiter.acted_ticks),
    );
    extra.insert(
        "limiter_acted_after_stall_or_start_ticks".into(),
        Value::from(snap.limiter.acted_after_stall_or_start_ticks),
    );
    // Issue 12 item 4: the master intensity and the host events.
    extra.insert(
        "intensity".into(),
        serde_json::json!({"target": snap.intensity_target, "current": snap.intensity}),
    );
    extra.insert(
        "host_events".into(),
        serde_json::json!({
            "pauses": snap.host_events.pauses,
            "jumps": snap.host_events.jumps,
            "restarts": snap.host_events.restarts,
            "active": snap.host_event.map(|e| e.name()),
        }),
    );
    // Driver feedback refused by its source address or its sequence echo (issue 14 item 4).
    extra.insert(
        "driver_refused".into(),
        serde_json::json!({
            "source": driver.refused_source,
            "sequence": driver.refused_sequence,
        }),
    );
    extra
}
