//! Training hyper-parameters, checked before anything is fitted.

use crate::error::{LearnError, param};
use primo_anechoic::PeriodParams;

/// Training hyper-parameters (checked by [`TrainParams::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainParams {
    /// Number of anechoic sources.
    pub n_sources: usize,
    /// Start of the region to search for cycles, seconds (after a dropped T-pose frame).
    pub start_secs: Option<f64>,
    /// End of that region, seconds.
    pub end_secs: Option<f64>,
    /// The period, seconds, instead of detecting it.
    pub period_secs: Option<f64>,
    /// Foot joint names `(left, right)` instead of finding them.
    pub feet: Option<(String, String)>,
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
    /// The quality gate: the fewest of its training cycles' variance (0..1) the primitive
    /// must explain for a model to be made.
    pub min_vaf: f64,
    /// How far one cycle's length may differ from the period when cycles are
    /// time-normalised (a fraction of the period).
    pub max_cycle_stretch: f64,
    /// How far each cycle's heading change may stray from the span's mean heading change
    /// per cycle, radians: a periodic span turns at a steady rate (a straight walk strays a
    /// few degrees; a walk with a 90 degree turn in it, about 30).
    pub max_heading_variation_rad: f64,
    /// The most a periodic span may turn per cycle on average, radians: a span that turns
    /// faster is a turn, not a gait (the shared walks and runs turn by at most 10 degrees
    /// per cycle; a walk with a 90 degree turn, 30 or more).
    pub max_turn_rad_per_cycle: f64,
    /// Keep the training span's turning as the primitive's own (`heading_rate_rad_per_cycle`
    /// and the lateral drift of the ground track): an unsteered character then walks the
    /// clip's curve. Off by default: a primitive walks straight unless steered.
    pub keep_turn: bool,
    /// Period detection and span selection.
    pub period: PeriodParams,
}

impl TrainParams {
    /// Defaults: 3 sources, 64 samples per cycle, quality gate 80 %.
    pub fn new() -> TrainParams {
        TrainParams {
            n_sources: 3,
            start_secs: None,
            end_secs: None,
            period_secs: None,
            feet: None,
            samples_per_cycle: 64,
            kernel_eps_grid: vec![0.02, 0.05, 0.1, 0.2],
            c_grid: vec![10.0, 100.0],
            loss_eps_grid: vec![0.005, 0.02],
            min_std_rad: 1e-3,
            min_vaf: 0.8,
            max_cycle_stretch: 0.15,
            max_heading_variation_rad: 15f64.to_radians(),
            max_turn_rad_per_cycle: 20f64.to_radians(),
            keep_turn: false,
            period: PeriodParams::default(),
        }
    }

    /// Check the parameters on their own (the clip is checked when training).
    pub fn validate(&self) -> Result<(), LearnError> {
        if self.n_sources == 0 {
            return Err(param("n_sources", "must be at least 1"));
        }
        if self.n_sources > 16 {
            return Err(param(
                "n_sources",
                format!("must be at most 16, got {}", self.n_sources),
            ));
        }
        if !(16..=1024).contains(&self.samples_per_cycle) {
            return Err(param(
                "samples_per_cycle",
                format!("must be 16..1024, got {}", self.samples_per_cycle),
            ));
        }
        for (name, grid) in [
            ("kernel_eps_grid", &self.kernel_eps_grid),
            ("c_grid", &self.c_grid),
            ("loss_eps_grid", &self.loss_eps_grid),
        ] {
            if grid.is_empty() || grid.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(param(name, "values must be finite and > 0"));
            }
        }
        for (name, v) in [("start_secs", self.start_secs), ("end_secs", self.end_secs)] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(param(
                    name,
                    format!("must be a finite number >= 0, got {v}"),
                ));
            }
        }
        if let (Some(s), Some(e)) = (self.start_secs, self.end_secs)
            && e <= s
        {
            return Err(param(
                "end_secs",
                format!("must be after start_secs ({s} s), got {e} s"),
            ));
        }
        if let Some(p) = self.period_secs
            && !(p.is_finite() && p > 0.0)
        {
            return Err(param(
                "period_secs",
                format!("must be a finite number > 0, got {p}"),
            ));
        }
        if !(self.min_std_rad.is_finite() && self.min_std_rad >= 0.0) {
            return Err(param("min_std_rad", "must be finite and >= 0"));
        }
        if !(self.min_vaf.is_finite() && (0.0..=1.0).contains(&self.min_vaf)) {
            return Err(param(
                "min_vaf",
                format!("must be between 0 and 1, got {}", self.min_vaf),
            ));
        }
        if !(self.max_cycle_stretch.is_finite() && (0.0..0.5).contains(&self.max_cycle_stretch)) {
            return Err(param(
                "max_cycle_stretch",
                format!("must be in 0..0.5, got {}", self.max_cycle_stretch),
            ));
        }
        for (name, v) in [
            ("max_heading_variation_rad", self.max_heading_variation_rad),
            ("max_turn_rad_per_cycle", self.max_turn_rad_per_cycle),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(param(name, format!("must be > 0, got {v}")));
            }
        }
        if let Some((l, r)) = &self.feet
            && l == r
        {
            return Err(param(
                "feet",
                format!("the left and right foot must be different joints, got `{l}` twice"),
            ));
        }
        self.period
            .validate()
            .map_err(|e| param("period", e.to_string()))
    }
}

impl Default for TrainParams {
    fn default() -> Self {
        TrainParams::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_bad_value_names_its_parameter() {
        type Edit = Box<dyn Fn(&mut TrainParams)>;
        let cases: Vec<(&str, Edit)> = vec![
            ("n_sources", Box::new(|p| p.n_sources = 0)),
            ("samples_per_cycle", Box::new(|p| p.samples_per_cycle = 3)),
            ("c_grid", Box::new(|p| p.c_grid = vec![f64::NAN])),
            ("start_secs", Box::new(|p| p.start_secs = Some(-1.0))),
            (
                "end_secs",
                Box::new(|p| {
                    p.start_secs = Some(2.0);
                    p.end_secs = Some(1.0);
                }),
            ),
            (
                "period_secs",
                Box::new(|p| p.period_secs = Some(f64::INFINITY)),
            ),
            ("min_vaf", Box::new(|p| p.min_vaf = 1.5)),
            ("min_vaf", Box::new(|p| p.min_vaf = -0.1)),
            (
                "feet",
                Box::new(|p| p.feet = Some(("lFoot".into(), "lFoot".into()))),
            ),
        ];
        assert!(TrainParams::new().validate().is_ok());
        for (name, set) in cases {
            let mut p = TrainParams::new();
            set(&mut p);
            let e = p.validate().expect_err(name).to_string();
            assert!(e.contains(name), "{name}: {e}");
        }
    }
}
