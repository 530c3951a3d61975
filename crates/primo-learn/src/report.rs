//! What training measured about one clip, and the one place its `--json` keys are built (the
//! CLI's `primo train --json`, and the Python binding's `Model.report`, print this object).

use crate::sources::SvrChoice;
use primo_anechoic::PeriodCandidate;
use primo_model::ModelFile;
use serde_json::{Value, json};

/// One clip's figures from its preparation, period search, span and cycles (the same for a
/// clip trained on its own and for one style of several).
#[derive(Debug, Clone, PartialEq)]
pub struct ClipFigures {
    /// VAF of the mean cycle against every time-normalised cycle: the ceiling for any
    /// one-cycle model (what is left is cycle-to-cycle variation).
    pub vaf_mean_cycle: f64,
    /// The same for the plain fixed-length cut of the span (never above `vaf_mean_cycle`).
    pub vaf_mean_cycle_fixed: f64,
    /// VAF of the mean cycle against each cycle on its own.
    pub cycle_vaf: Vec<f64>,
    /// The span's score: how well each of its cycles is explained by the mean of the
    /// others (leave-one-out VAF, before time normalisation).
    pub span_score: f64,
    /// The period found (or given) before time normalisation, seconds.
    pub detected_period_secs: f64,
    /// Summed autocorrelation at the detected period (`None` when it was given).
    pub period_strength: Option<f64>,
    /// The periods weighed (empty when the period was given).
    pub period_candidates: Vec<PeriodCandidate>,
    /// Whether the clip was converted from Z-up.
    pub converted_from_z_up: bool,
    /// The floor's slope along the walking direction that was levelled, radians.
    pub floor_slope_rad: f64,
}

/// The keys of one clip's training (`primo train --json`; a model of several styles: its
/// first style's, to which the styles' own keys are added): `model` is the file written
/// (`None`: null, nothing written yet).
pub fn clip_json(
    model_path: Option<&str>,
    m: &ModelFile,
    f: &ClipFigures,
    channels_used: usize,
    svr_choice: &[SvrChoice],
) -> Value {
    let secs = |c: &PeriodCandidate| {
        json!({
            "period_secs": c.period_secs,
            "autocorrelation": c.autocorrelation,
            "span_score": c.span.map(|s| s.score),
            "cycles": c.span.map(|s| s.cycles),
            "chosen": (c.period_secs - f.detected_period_secs).abs() < 1e-9,
        })
    };
    let mut j = file_json(model_path, m);
    if m.is_once() {
        // No period, cycles or span search: the move is its own and only "cycle".
        let extra = json!({
            "detected_period_secs": null,
            "period_strength": null,
            "period_candidates": [],
            "span_score": null,
            "channels_used": channels_used,
            "vaf_mean_cycle": null,
            "vaf_mean_cycle_fixed": null,
            "cycle_vaf": [],
            "converted_from_z_up": f.converted_from_z_up,
            "floor_slope_deg": f.floor_slope_rad.to_degrees(),
            "svr": svr_json(svr_choice),
        });
        if let (Value::Object(j), Value::Object(extra)) = (&mut j, extra) {
            j.extend(extra);
        }
        return j;
    }
    let extra = json!({
        "detected_period_secs": f.detected_period_secs,
        "period_strength": f.period_strength,
        "period_candidates": f.period_candidates.iter().map(secs).collect::<Vec<_>>(),
        "span_score": f.span_score,
        "channels_used": channels_used,
        "vaf_mean_cycle": f.vaf_mean_cycle,
        "vaf_mean_cycle_fixed": f.vaf_mean_cycle_fixed,
        "cycle_vaf": f.cycle_vaf,
        "converted_from_z_up": f.converted_from_z_up,
        "floor_slope_deg": f.floor_slope_rad.to_degrees(),
        "svr": svr_json(svr_choice),
    });
    if let (Value::Object(j), Value::Object(extra)) = (&mut j, extra) {
        j.extend(extra);
    }
    j
}

fn svr_json(svr_choice: &[SvrChoice]) -> Vec<Value> {
    svr_choice
        .iter()
        .map(|c| json!({"kernel_eps": c.kernel_eps, "c": c.c, "epsilon": c.loss_eps}))
        .collect()
}

/// The keys of [`clip_json`] that a model file holds by itself (what the Python binding's
/// `Model.report` gives for a model loaded from a file): the period, cycles and span, the
/// VAFs, support vectors and RMS error, the root motion's figures, the feet and the joints
/// learned in another Euler order. The figures of the period search and the clip's
/// preparation (candidates, span score, mean-cycle VAFs, SVR choice) are training's alone.
pub fn file_json(model_path: Option<&str>, m: &ModelFile) -> Value {
    json!({
        "model": model_path,
        "kind": m.kind.as_str(),
        "duration_secs": m.duration_secs,
        "period_secs": m.period_secs,
        "cycles": m.clip.cycles,
        "span_secs": [m.clip.start_secs, m.clip.end_secs],
        "vaf_sources": m.metrics.vaf_sources,
        "vaf_primitive": m.metrics.vaf_primitive,
        "support_vectors": m.metrics.support_vectors,
        "rms_error_deg": m.metrics.rms_error_deg,
        "dropped_tpose_frame": m.clip.dropped_tpose_frame,
        "floor_height": m.root_motion.floor_height,
        "speed_per_sec": m.root_motion.forward_speed_per_sec,
        "planted_speed_per_sec": m.root_motion.planted_speed_per_sec,
        "heading_rate_rad_per_cycle": m.root_motion.heading_rate_rad_per_cycle,
        "feet": m.feet.iter().map(|f| m.skeleton.joints[f.joint].name.clone()).collect::<Vec<_>>(),
        "reexpressed_joints": reexpressed_joints(m),
    })
}

/// The joints learned in another Euler order than their own (format 4): `joint`,
/// `learned_order`, `output_order`.
pub fn reexpressed_joints(m: &ModelFile) -> Vec<Value> {
    m.bvh_skeleton()
        .joints
        .iter()
        .zip(m.output_rotation_orders())
        .filter_map(|(j, out)| {
            let out = out?;
            Some(json!({
                "joint": j.name,
                "learned_order": j.euler_order().map(|o| o.to_string()),
                "output_order": out.to_string(),
            }))
        })
        .collect()
}
