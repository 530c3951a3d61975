//! The training pipeline.

use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use primo_anechoic::{AnechoicParams, PeriodParams, detect_period, whole_cycle_span};
use primo_bvh::{Bvh, Channel, UpAxis};
use primo_model::{
    ChannelData, ClipInfo, FORMAT_NAME, FORMAT_VERSION, FootData, JointData, Metrics, ModelFile,
    Primitive, RootMotion, SkeletonData, SourceSvr,
};
use std::f64::consts::TAU;

/// Everything that can go wrong in training.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// A parameter is impossible.
    #[error("invalid {name}: {message}")]
    InvalidParameter {
        /// The parameter (as the CLI spells it).
        name: &'static str,
        /// Why.
        message: String,
    },
    /// The clip cannot be learned from as asked.
    #[error("{0}")]
    Clip(String),
    /// Period detection or source separation failed.
    #[error(transparent)]
    Anechoic(#[from] primo_anechoic::AnechoicError),
    /// The SVR solver failed.
    #[error("SVR training failed for source {source_index}: {message}")]
    Svr {
        /// Which source.
        source_index: usize,
        /// linfa's message.
        message: String,
    },
    /// The model failed validation (a bug if it happens).
    #[error(transparent)]
    Model(#[from] primo_model::ModelError),
}

fn param(name: &'static str, message: impl Into<String>) -> LearnError {
    LearnError::InvalidParameter {
        name,
        message: message.into(),
    }
}

/// Training hyper-parameters (checked by [`TrainParams::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainParams {
    /// Number of anechoic sources.
    pub n_sources: usize,
    /// Start of the span to search for cycles, seconds.
    pub start_secs: Option<f64>,
    /// End of that span, seconds.
    pub end_secs: Option<f64>,
    /// The period, seconds, instead of detecting it.
    pub period_secs: Option<f64>,
    /// Foot joint names `(left, right)` instead of finding them.
    pub feet: Option<(String, String)>,
    /// Seed (grid-search order and the anechoic restarts).
    pub seed: u64,
    /// Samples per cycle after resampling.
    pub samples_per_cycle: usize,
    /// Kernel widths tried (`eps` of `exp(-d^2/eps)`).
    pub kernel_eps_grid: Vec<f64>,
    /// C values tried.
    pub c_grid: Vec<f64>,
    /// Epsilon-insensitive loss widths tried (sources have unit variance).
    pub loss_eps_grid: Vec<f64>,
    /// Channels that move less than this (std, radians) keep their mean.
    pub min_std_rad: f64,
}

impl TrainParams {
    /// Defaults: 3 sources, 64 samples per cycle, seed 1.
    pub fn new() -> TrainParams {
        TrainParams {
            n_sources: 3,
            start_secs: None,
            end_secs: None,
            period_secs: None,
            feet: None,
            seed: 1,
            samples_per_cycle: 64,
            kernel_eps_grid: vec![0.02, 0.05, 0.1, 0.2],
            c_grid: vec![10.0, 100.0],
            loss_eps_grid: vec![0.005, 0.02],
            min_std_rad: 1e-3,
        }
    }

    /// Check the parameters on their own.
    pub fn validate(&self) -> Result<(), LearnError> {
        if self.n_sources == 0 {
            return Err(param("--sources", "must be at least 1"));
        }
        if self.samples_per_cycle < 16 {
            return Err(param("samples_per_cycle", "must be at least 16"));
        }
        for (name, grid) in [
            ("kernel width", &self.kernel_eps_grid),
            ("C", &self.c_grid),
            ("epsilon", &self.loss_eps_grid),
        ] {
            if grid.is_empty() || grid.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(LearnError::InvalidParameter {
                    name: "SVR grid",
                    message: format!("{name} values must be finite and > 0"),
                });
            }
        }
        for (name, v) in [
            ("--start", self.start_secs),
            ("--end", self.end_secs),
            ("--period", self.period_secs),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(LearnError::InvalidParameter {
                    name,
                    message: format!("must be a finite number >= 0, got {v}"),
                });
            }
        }
        Ok(())
    }
}

impl Default for TrainParams {
    fn default() -> Self {
        TrainParams::new()
    }
}

/// What training measured and chose.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// The model.
    pub model: ModelFile,
    /// Chosen kernel eps, C and epsilon per source.
    pub svr_choice: Vec<(f64, f64, f64)>,
    /// Moving channels used.
    pub channels_used: usize,
    /// VAF of the mean cycle itself against every cycle: the ceiling for any one-cycle model
    /// (what is left is cycle-to-cycle variation).
    pub vaf_mean_cycle: f64,
    /// VAF of the mean cycle against each cycle on its own.
    pub cycle_vaf: Vec<f64>,
}

/// Detect a converter's T-pose first frame: frame 0 much farther from frame 1 than any other
/// consecutive pair is from each other.
pub fn has_tpose_first_frame(bvh: &Bvh) -> bool {
    let n = bvh.frames();
    if n < 10 {
        return false;
    }
    let dist = |a: usize, b: usize| -> f64 {
        let (ra, rb) = (bvh.motion.row(a), bvh.motion.row(b));
        let mut d = 0.0;
        for j in &bvh.skeleton.joints {
            for (k, c) in j.channels.iter().enumerate() {
                if c.is_rotation() {
                    let i = j.first_channel + k;
                    let x = (ra[i] - rb[i] + 180.0).rem_euclid(360.0) - 180.0;
                    d += x * x;
                }
            }
        }
        d.sqrt()
    };
    let first = dist(0, 1);
    let mut steps: Vec<f64> = (1..n - 1).map(|f| dist(f, f + 1)).collect();
    steps.sort_by(f64::total_cmp);
    let p99 = steps[(steps.len() * 99 / 100).min(steps.len() - 1)];
    first > 10.0 * p99.max(1e-6) && first > 20.0
}

/// Train a primitive from a clip. `name` is the clip's file name (stored in the model);
/// `progress` receives short stage names.
pub fn train(
    bvh: &Bvh,
    name: &str,
    params: &TrainParams,
    progress: &dyn Fn(&str),
) -> Result<TrainReport, LearnError> {
    params.validate()?;
    primo_anechoic::check_frame_time(bvh.frame_time_secs())?;
    if bvh.skeleton.joints.len() > primo_model::MAX_JOINTS {
        return Err(LearnError::Clip(format!(
            "{name}: {} joints; a model may have at most {}",
            bvh.skeleton.joints.len(),
            primo_model::MAX_JOINTS
        )));
    }
    let mut bvh = bvh.clone();
    progress("preparing curves");
    let dropped_tpose = has_tpose_first_frame(&bvh);
    if dropped_tpose {
        let c = bvh.motion.channels;
        bvh.motion.values.drain(..c);
    }
    if bvh.detect_up_axis() == UpAxis::Z {
        bvh.convert_up_axis(UpAxis::Z, UpAxis::Y);
    }
    let dt = bvh.frame_time_secs();
    let frames = bvh.frames();
    let all = bvh.rotation_curves();
    let moving: Vec<usize> = (0..all.channels.len())
        .filter(|&c| all.std_dev(c) >= params.min_std_rad)
        .collect();
    if moving.is_empty() {
        return Err(LearnError::Clip(format!(
            "{name}: no rotation channel moves"
        )));
    }
    if params.n_sources > moving.len() {
        return Err(param(
            "--sources",
            format!(
                "{} sources for {} moving channels",
                params.n_sources,
                moving.len()
            ),
        ));
    }
    let curves = all.select(&moving);
    let nc = moving.len();
    let x = Array2::from_shape_vec((frames, nc), curves.values.clone())
        .map_err(|e| LearnError::Clip(format!("{name}: {e}")))?;
    // The region to search for cycles.
    let duration = frames as f64 * dt;
    let start = params.start_secs.unwrap_or(0.0);
    let end = params.end_secs.unwrap_or(duration).min(duration);
    if end <= start {
        return Err(param(
            "--start/--end",
            format!("the span {start}..{end} s is empty or outside the clip (0..{duration:.3} s)"),
        ));
    }
    let f0 = (start / dt).round() as usize;
    let f1 = ((end / dt).round() as usize).min(frames);
    let region = x.slice(ndarray::s![f0..f1, ..]);
    let period_secs = match params.period_secs {
        Some(p) => p,
        None => match detect_period(region, dt, &PeriodParams::default()) {
            Ok(p) => p.period_secs,
            Err(primo_anechoic::AnechoicError::NoClearPeriod { strength, .. }) => {
                return Err(LearnError::Clip(format!(
                    "{name}: no clear period (best autocorrelation {strength:.2}): this clip does not look periodic; give a span of whole cycles with --start/--end and the period with --period"
                )));
            }
            Err(e) => return Err(e.into()),
        },
    };
    let period_frames = period_secs / dt;
    if period_frames * 1.0 > (f1 - f0) as f64 - 1.0 {
        return Err(LearnError::Clip(format!(
            "{name}: the span ({:.3} s) is shorter than one cycle ({period_secs:.3} s)",
            (f1 - f0) as f64 * dt
        )));
    }
    let span = whole_cycle_span(region, period_frames)?;
    let k_cycles = span.cycles;
    let span_start = f0 + span.start_frame;
    // Cycles: resampled to N samples each, time-normalised (each cycle's own start and
    // length fitted to the mean cycle), irregular end cycles trimmed.
    progress("aligning cycles");
    let n = params.samples_per_cycle;
    let sample = |col: usize, frame: f64| -> f64 {
        let f = frame.clamp(0.0, (frames - 1) as f64);
        let i = (f.floor() as usize).min(frames - 2);
        let a = f - i as f64;
        x[[i, col]] * (1.0 - a) + x[[i + 1, col]] * a
    };
    let extract = |start: f64, len: f64| -> Array2<f64> {
        Array2::from_shape_fn((n, nc), |(s, c)| {
            sample(c, start + len * s as f64 / n as f64)
        })
    };
    let mean_of = |cycles: &[Array2<f64>]| -> Array2<f64> {
        let mut m = Array2::<f64>::zeros((n, nc));
        for c in cycles {
            m += c;
        }
        m / cycles.len() as f64
    };
    let mut bounds: Vec<(f64, f64)> = (0..k_cycles)
        .map(|k| (span_start as f64 + k as f64 * period_frames, period_frames))
        .collect();
    let mut cycles: Vec<Array2<f64>> = bounds.iter().map(|&(s, l)| extract(s, l)).collect();
    let mut mean_cycle = mean_of(&cycles);
    let realign =
        |bounds: &mut Vec<(f64, f64)>, cycles: &mut Vec<Array2<f64>>, mean: &Array2<f64>| {
            for (b, cyc) in bounds.iter_mut().zip(cycles.iter_mut()) {
                let mut best = (f64::INFINITY, *b);
                let max_shift = (period_frames / 8.0).max(1.0);
                let mut d = -max_shift;
                while d <= max_shift + 1e-9 {
                    for q in 0..=30 {
                        let len = period_frames * (0.85 + 0.01 * q as f64);
                        let start = b.0 + d;
                        if start < 0.0 || start + len > (frames - 1) as f64 {
                            continue;
                        }
                        let mut e = 0.0;
                        for smp in 0..n {
                            let f = start + len * smp as f64 / n as f64;
                            for c in 0..nc {
                                let v = sample(c, f) - mean[[smp, c]];
                                e += v * v;
                            }
                        }
                        if e < best.0 {
                            best = (e, (start, len));
                        }
                    }
                    d += 0.5;
                }
                *b = best.1;
                *cyc = extract(b.0, b.1);
            }
        };
    for _ in 0..2 {
        realign(&mut bounds, &mut cycles, &mean_cycle);
        mean_cycle = mean_of(&cycles);
    }
    // Trim irregular end cycles (far below the median cycle's fit), keeping at least two.
    loop {
        if cycles.len() <= 2 {
            break;
        }
        let fits: Vec<f64> = cycles.iter().map(|c| cycle_fit(c, &mean_cycle)).collect();
        let mut sorted = fits.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let (first, last) = (fits[0], fits[fits.len() - 1]);
        if first.min(last) >= median - 0.08 {
            break;
        }
        if first <= last {
            cycles.remove(0);
            bounds.remove(0);
        } else {
            cycles.pop();
            bounds.pop();
        }
        mean_cycle = mean_of(&cycles);
        realign(&mut bounds, &mut cycles, &mean_cycle);
        mean_cycle = mean_of(&cycles);
    }
    let k_cycles = cycles.len();
    let span_start_f = bounds[0].0;
    let span_end_f = bounds[k_cycles - 1].0 + bounds[k_cycles - 1].1;
    let period_frames = (span_end_f - span_start_f) / k_cycles as f64;
    let period_secs = period_frames * dt;
    let span_start = span_start_f.round() as usize;
    // Anechoic sources of the mean cycle.
    progress("separating sources");
    let cycle_dt = period_secs / n as f64;
    let mut ap = AnechoicParams::new(params.n_sources);
    ap.seed = params.seed;
    let an = ap.fit(mean_cycle.view(), cycle_dt)?;
    // SVR per source.
    progress("training SVRs");
    let phases: Vec<f64> = (0..n).map(|s| TAU * s as f64 / n as f64).collect();
    let radii = [0.8, 1.0, 1.2];
    let mut sources = Vec::with_capacity(params.n_sources);
    let mut choice = Vec::with_capacity(params.n_sources);
    for j in 0..params.n_sources {
        let target: Vec<f64> = (0..n).map(|s| an.sources[[s, j]]).collect();
        let (svr, ch) = fit_source(j, &phases, &target, &radii, params)?;
        sources.push(svr);
        choice.push(ch);
    }
    // Channels: every rotation channel of the skeleton, moving ones with their mixture.
    let mut channels = Vec::with_capacity(all.channels.len());
    for (c, cc) in all.channels.iter().enumerate() {
        let channel = Channel::Rotation(cc.axis).name().to_string();
        match moving.iter().position(|&m| m == c) {
            Some(mi) => channels.push(ChannelData {
                joint: cc.joint,
                channel,
                mean_rad: an.means[mi],
                weights: (0..params.n_sources).map(|j| an.weights[[mi, j]]).collect(),
                delays_secs: (0..params.n_sources)
                    .map(|j| an.delays_secs[[mi, j]])
                    .collect(),
            }),
            None => {
                let col = all.column(c);
                channels.push(ChannelData {
                    joint: cc.joint,
                    channel,
                    mean_rad: col.iter().sum::<f64>() / col.len().max(1) as f64,
                    weights: vec![0.0; params.n_sources],
                    delays_secs: vec![0.0; params.n_sources],
                });
            }
        }
    }
    progress("root motion and feet");
    let skeleton = SkeletonData {
        up_axis: "y".into(),
        unit: bvh.unit.as_str().into(),
        joints: bvh
            .skeleton
            .joints
            .iter()
            .map(|j| JointData {
                name: j.name.clone(),
                parent: j.parent,
                offset: [j.offset.x, j.offset.y, j.offset.z],
                channels: j.channels.iter().map(|c| c.name().to_string()).collect(),
                end_sites: j.end_sites.iter().map(|e| [e.x, e.y, e.z]).collect(),
            })
            .collect(),
    };
    let (root_motion, feet) = root_and_feet(&bvh, span_start, k_cycles, period_frames, n, params)?;
    let mut model = ModelFile {
        format: FORMAT_NAME.into(),
        format_version: FORMAT_VERSION,
        producer: format!("primo {}", env!("CARGO_PKG_VERSION")),
        clip: ClipInfo {
            name: name.to_string(),
            start_secs: span_start_f * dt,
            end_secs: span_end_f * dt,
            cycles: k_cycles,
            dropped_tpose_frame: dropped_tpose,
        },
        skeleton,
        period_secs,
        omega_rad_per_sec: TAU / period_secs,
        channels,
        sources,
        root_motion,
        feet,
        metrics: Metrics {
            vaf_sources: 0.0,
            vaf_primitive: 0.0,
            rms_error_deg: 0.0,
            support_vectors: 0,
        },
    };
    // Metrics.
    progress("measuring");
    let recon = an.reconstruct();
    let prim = Primitive::new(model.clone())?;
    let mut angles = vec![0.0; prim.n_channels()];
    let mut synth = Array2::<f64>::zeros((n, nc));
    for (s, phi) in phases.iter().enumerate() {
        prim.joint_angles([phi.cos(), phi.sin()], &mut angles);
        for (mi, &c) in moving.iter().enumerate() {
            synth[[s, mi]] = angles[c];
        }
    }
    let (vaf_primitive, rms, shifts) = compare(&cycles, &synth, None);
    let (vaf_sources, _, _) = compare(&cycles, &recon, Some(&shifts));
    let (vaf_mean_cycle, _, _) = compare(&cycles, &mean_cycle, Some(&shifts));
    let cycle_vaf: Vec<f64> = cycles
        .iter()
        .zip(&shifts)
        .map(|(c, sh)| compare(std::slice::from_ref(c), &mean_cycle, Some(&[*sh])).0)
        .collect();
    model.metrics = Metrics {
        vaf_sources,
        vaf_primitive,
        rms_error_deg: rms.to_degrees(),
        support_vectors: model.sources.iter().map(|s| s.support_vectors.len()).sum(),
    };
    model.validate()?;
    Ok(TrainReport {
        model,
        svr_choice: choice,
        channels_used: nc,
        vaf_mean_cycle,
        cycle_vaf,
    })
}

/// VAF of `model` against one cycle (relative to the cycle's own variance).
fn cycle_fit(cycle: &Array2<f64>, model: &Array2<f64>) -> f64 {
    let (n, c) = cycle.dim();
    let mut res = 0.0;
    let mut var = 0.0;
    for k in 0..c {
        let m = (0..n).map(|s| cycle[[s, k]]).sum::<f64>() / n as f64;
        for s in 0..n {
            res += (cycle[[s, k]] - model[[s, k]]).powi(2);
            var += (cycle[[s, k]] - m).powi(2);
        }
    }
    if var > 0.0 { 1.0 - res / var } else { 1.0 }
}

/// VAF and RMS of a one-cycle `model` (n x c) against every cycle, each cycle aligned by the
/// circular shift (within an eighth of a cycle) that fits it best, unless `shifts` are given.
fn compare(
    cycles: &[Array2<f64>],
    model: &Array2<f64>,
    shifts: Option<&[usize]>,
) -> (f64, f64, Vec<usize>) {
    let (n, c) = model.dim();
    let mut grand = vec![0.0; c];
    for cyc in cycles {
        for s in 0..n {
            for k in 0..c {
                grand[k] += cyc[[s, k]];
            }
        }
    }
    let count = (cycles.len() * n) as f64;
    grand.iter_mut().for_each(|g| *g /= count);
    let mut res = 0.0;
    let mut var = 0.0;
    let mut chosen = Vec::with_capacity(cycles.len());
    let max_shift = n / 8;
    for (ci, cyc) in cycles.iter().enumerate() {
        let err = |shift: usize| -> f64 {
            let mut e = 0.0;
            for s in 0..n {
                let m = (s + shift) % n;
                for k in 0..c {
                    let d = cyc[[s, k]] - model[[m, k]];
                    e += d * d;
                }
            }
            e
        };
        let shift = match shifts {
            Some(sh) => sh[ci],
            None => {
                (0..=2 * max_shift)
                    .map(|d| (d + n - max_shift) % n)
                    .map(|sh| (err(sh), sh))
                    .fold((f64::INFINITY, 0), |a, b| if b.0 < a.0 { b } else { a })
                    .1
            }
        };
        chosen.push(shift);
        res += err(shift);
        for s in 0..n {
            for k in 0..c {
                let d = cyc[[s, k]] - grand[k];
                var += d * d;
            }
        }
    }
    let vaf = if var > 0.0 { 1.0 - res / var } else { 1.0 };
    let rms = (res / (count * c as f64)).sqrt();
    (vaf, rms, chosen)
}

/// Fit one source's SVR: grid search with every fourth phase held out, then a refit on all.
fn fit_source(
    j: usize,
    phases: &[f64],
    target: &[f64],
    radii: &[f64],
    params: &TrainParams,
) -> Result<(SourceSvr, (f64, f64, f64)), LearnError> {
    let build = |keep: &dyn Fn(usize) -> bool| -> (Array2<f64>, Array1<f64>) {
        let mut rows = Vec::new();
        let mut ys = Vec::new();
        for (s, phi) in phases.iter().enumerate() {
            if !keep(s) {
                continue;
            }
            for r in radii {
                rows.push([r * phi.cos(), r * phi.sin()]);
                ys.push(target[s]);
            }
        }
        let x = Array2::from_shape_fn((rows.len(), 2), |(i, k)| rows[i][k]);
        (x, Array1::from(ys))
    };
    let fit = |x: &Array2<f64>,
               y: &Array1<f64>,
               eps: f64,
               c: f64,
               loss: f64|
     -> Result<Svm<f64, f64>, LearnError> {
        let ds = Dataset::new(x.clone(), y.clone());
        Svm::<f64, f64>::params()
            .c_svr(c, Some(loss))
            .gaussian_kernel(eps)
            .eps(1e-3)
            .shrinking(false)
            .fit(&ds)
            .map_err(|e| LearnError::Svr {
                source_index: j,
                message: e.to_string(),
            })
    };
    let (xt, yt) = build(&|s| s % 4 != 0);
    let mut best = (
        f64::INFINITY,
        (
            params.kernel_eps_grid[0],
            params.c_grid[0],
            params.loss_eps_grid[0],
        ),
    );
    for &eps in &params.kernel_eps_grid {
        for &c in &params.c_grid {
            for &loss in &params.loss_eps_grid {
                let m = fit(&xt, &yt, eps, c, loss)?;
                let mut e = 0.0;
                for (s, phi) in phases.iter().enumerate().filter(|(s, _)| s % 4 == 0) {
                    let p = m.predict(ndarray::array![phi.cos(), phi.sin()]);
                    e += (p - target[s]).powi(2);
                }
                // Prefer the earlier (simpler) setting on ties: strict improvement only.
                if e < best.0 * (1.0 - 1e-9) {
                    best = (e, (eps, c, loss));
                }
            }
        }
    }
    let (eps, c, loss) = best.1;
    let (x, y) = build(&|_| true);
    let m = fit(&x, &y, eps, c, loss)?;
    Ok((export_svr(&m, &x, eps), (eps, c, loss)))
}

/// The model file's form of a linfa SVR: the training points with a non-zero coefficient
/// (linfa's own threshold), their coefficients, and `-rho` as the bias. Evaluating
/// `bias + sum c_k exp(-|z - v_k|^2 / eps)` reproduces linfa's prediction.
fn export_svr(m: &Svm<f64, f64>, x: &Array2<f64>, kernel_eps: f64) -> SourceSvr {
    let mut support_vectors = Vec::new();
    let mut coefficients = Vec::new();
    for (i, a) in m.alpha.iter().enumerate() {
        if a.abs() > 100.0 * f64::EPSILON {
            support_vectors.push([x[[i, 0]], x[[i, 1]]]);
            coefficients.push(*a);
        }
    }
    SourceSvr {
        kernel_eps,
        bias: -m.rho,
        support_vectors,
        coefficients,
    }
}

fn side_of(name: &str) -> Option<&'static str> {
    let l = name.to_ascii_lowercase();
    let b = name.as_bytes();
    if l.contains("left")
        || l.ends_with("_l")
        || l.starts_with("l_")
        || (b.len() > 1 && b[0] == b'l' && b[1].is_ascii_uppercase())
        || (b.len() > 1 && b[0] == b'L' && b[1].is_ascii_uppercase())
    {
        Some("left")
    } else if l.contains("right")
        || l.ends_with("_r")
        || l.starts_with("r_")
        || (b.len() > 1 && b[0] == b'r' && b[1].is_ascii_uppercase())
        || (b.len() > 1 && b[0] == b'R' && b[1].is_ascii_uppercase())
    {
        Some("right")
    } else {
        None
    }
}

/// The foot joints: `--feet` names, else joints named like a foot or ankle on each side (the
/// lowest in the rest pose when several), else the two lowest leaf joints.
fn find_feet(bvh: &Bvh, params: &TrainParams) -> Result<[usize; 2], LearnError> {
    let sk = &bvh.skeleton;
    if let Some((l, r)) = &params.feet {
        let find = |n: &str| {
            sk.find(n).ok_or_else(|| {
                let names: Vec<&str> = sk.joints.iter().map(|j| j.name.as_str()).collect();
                param(
                    "--feet",
                    format!("no joint `{n}` (joints: {})", names.join(", ")),
                )
            })
        };
        return Ok([find(l)?, find(r)?]);
    }
    let rest = bvh.rest_positions();
    let height = |i: usize| rest[i].y;
    let pick = |side: &str| -> Option<usize> {
        sk.joints
            .iter()
            .enumerate()
            .filter(|(_, j)| {
                let l = j.name.to_ascii_lowercase();
                (l.contains("foot") || l.contains("ankle"))
                    && !l.contains("toe")
                    && side_of(&j.name) == Some(side)
            })
            .map(|(i, _)| i)
            .min_by(|&a, &b| height(a).total_cmp(&height(b)))
    };
    if let (Some(l), Some(r)) = (pick("left"), pick("right")) {
        return Ok([l, r]);
    }
    // Geometry: the two lowest joints without children, on opposite sides of the pelvis.
    let leaves: Vec<usize> = (0..sk.joints.len())
        .filter(|&i| sk.children(i).next().is_none())
        .collect();
    let mut by_height = leaves.clone();
    by_height.sort_by(|&a, &b| height(a).total_cmp(&height(b)));
    if by_height.len() >= 2 {
        let (a, b) = (by_height[0], by_height[1]);
        return Ok(if rest[a].x >= rest[b].x {
            [a, b]
        } else {
            [b, a]
        });
    }
    Err(LearnError::Clip(
        "could not find two feet: give them with --feet LEFT,RIGHT".into(),
    ))
}

fn root_and_feet(
    bvh: &Bvh,
    span_start: usize,
    cycles: usize,
    period_frames: f64,
    n: usize,
    params: &TrainParams,
) -> Result<(RootMotion, Vec<FootData>), LearnError> {
    let pelvis = bvh.pelvis_joint();
    let feet = find_feet(bvh, params)?;
    let frames = bvh.frames();
    let end =
        ((span_start as f64 + cycles as f64 * period_frames).round() as usize).min(frames - 1);
    let mut world = Vec::new();
    let mut pelvis_track = Vec::with_capacity(end - span_start + 1);
    let mut foot_tracks = [Vec::new(), Vec::new()];
    for f in span_start..=end {
        bvh.world_from_joint_into(f, &mut world)
            .map_err(|e| LearnError::Clip(e.to_string()))?;
        pelvis_track.push(world[pelvis].translation.vector);
        for (k, &ft) in feet.iter().enumerate() {
            foot_tracks[k].push(world[ft].translation.vector);
        }
    }
    let first = pelvis_track[0];
    let last = pelvis_track[pelvis_track.len() - 1];
    let ground = nalgebra::Vector2::new(last.x - first.x, last.z - first.z).norm();
    let secs = (pelvis_track.len() - 1) as f64 * bvh.frame_time_secs();
    let height_mean = pelvis_track.iter().map(|p| p.y).sum::<f64>() / pelvis_track.len() as f64;
    // Resample a height track over the mean cycle.
    let cycle_mean = |track: &[nalgebra::Vector3<f64>]| -> Vec<f64> {
        (0..n)
            .map(|s| {
                let mut acc = 0.0;
                for k in 0..cycles {
                    let f = (k as f64 + s as f64 / n as f64) * period_frames;
                    let i = (f.floor() as usize).min(track.len() - 2);
                    let a = (f - i as f64).clamp(0.0, 1.0);
                    acc += track[i].y * (1.0 - a) + track[i + 1].y * a;
                }
                acc / cycles as f64
            })
            .collect()
    };
    let bob: Vec<f64> = cycle_mean(&pelvis_track)
        .iter()
        .map(|h| h - height_mean)
        .collect();
    let mut foot_data = Vec::new();
    for (k, side) in ["left", "right"].iter().enumerate() {
        let h = cycle_mean(&foot_tracks[k]);
        let lo = h.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = h.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let threshold = lo + 0.2 * (hi - lo);
        let down: Vec<bool> = h.iter().map(|v| *v <= threshold).collect();
        foot_data.push(FootData {
            joint: feet[k],
            side: side.to_string(),
            contact: intervals(&down),
        });
    }
    Ok((
        RootMotion {
            pelvis_joint: pelvis,
            forward_speed_per_sec: if secs > 0.0 { ground / secs } else { 0.0 },
            height_mean,
            bob,
        },
        foot_data,
    ))
}

/// Runs of `true` in a circular sequence, as `[start, end]` phases.
fn intervals(down: &[bool]) -> Vec<[f64; 2]> {
    let n = down.len();
    if down.iter().all(|d| *d) {
        return vec![[0.0, 1.0]];
    }
    let Some(up) = down.iter().position(|d| !*d) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut s = 0;
    while s < n {
        let i = (up + s) % n;
        if down[i] {
            let start = i;
            let mut len = 0;
            while len < n && down[(start + len) % n] {
                len += 1;
            }
            out.push([start as f64 / n as f64, (start + len) as f64 / n as f64]);
            s += len;
        } else {
            s += 1;
        }
    }
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exported_svr_matches_linfa_prediction() {
        let n = 48;
        let rows: Vec<[f64; 2]> = (0..n)
            .flat_map(|s| {
                let phi = TAU * s as f64 / n as f64;
                [0.8, 1.0, 1.2].map(|r| [r * phi.cos(), r * phi.sin()])
            })
            .collect();
        let x = Array2::from_shape_fn((rows.len(), 2), |(i, k)| rows[i][k]);
        let y = Array1::from_iter(
            rows.iter()
                .map(|r| (r[1].atan2(r[0]) * 2.0).sin() + 0.3 * r[1].atan2(r[0]).cos()),
        );
        let m = Svm::<f64, f64>::params()
            .c_svr(10.0, Some(0.01))
            .gaussian_kernel(0.1)
            .eps(1e-3)
            .shrinking(false)
            .fit(&Dataset::new(x.clone(), y))
            .unwrap();
        let svr = export_svr(&m, &x, 0.1);
        assert!(svr.support_vectors.len() > 5);
        for k in 0..40 {
            let phi = 0.37 * k as f64;
            let r = 0.7 + 0.015 * k as f64;
            let z = [r * phi.cos(), r * phi.sin()];
            let ours = svr.bias
                + svr
                    .support_vectors
                    .iter()
                    .zip(&svr.coefficients)
                    .map(|(v, c)| {
                        c * (-((z[0] - v[0]).powi(2) + (z[1] - v[1]).powi(2)) / 0.1).exp()
                    })
                    .sum::<f64>();
            let theirs = m.predict(ndarray::array![z[0], z[1]]);
            assert!((ours - theirs).abs() < 1e-10, "{ours} vs {theirs}");
        }
    }
}
