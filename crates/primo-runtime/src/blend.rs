//! The style blend job: the pose of a character of a model of several styles, as the
//! weighted sum of its styles' tables at its phase, with its contact points from the pair
//! corrections or the legs' forward kinematics (module docs of [`crate::style`]).
//!
//! [`BlendPlan`] is what one character's blend reads at one moment (weights and table
//! cells), made a few characters ahead so its cells can be fetched; [`blend_styles`] reads
//! it. Neither sees the crowd.

use crate::baked::{CellGrid, Cells, cycle_fraction};
use crate::model::CharacterModel;
use crate::style::{MAX_EFFECTIVE, StyleState};

/// What the pose of a character of a model of several styles reads at one moment: its
/// styles' weights, the cells of their tables, and the cells of the pair tables when the
/// blend takes pair corrections ([`takes_pairs`]).
#[derive(Clone, Copy, Default)]
pub(crate) struct BlendPlan {
    eff: [(usize, f64); MAX_EFFECTIVE],
    n: usize,
    cells: Cells,
    pair_cells: Option<Cells>,
}

impl BlendPlan {
    /// The plan of a character with styles `style` at time `time_secs` and state `(r, phase)`.
    #[inline]
    pub(crate) fn new(
        model: &CharacterModel,
        style: &StyleState,
        time_secs: f64,
        r: f64,
        phase: f64,
    ) -> BlendPlan {
        let mut plan = BlendPlan::default();
        plan.set(model, style, time_secs, r, phase);
        plan
    }

    /// [`BlendPlan::new`] in place.
    #[inline]
    pub(crate) fn set(
        &mut self,
        model: &CharacterModel,
        style: &StyleState,
        time_secs: f64,
        r: f64,
        phase: f64,
    ) {
        self.n = style.effective(time_secs, &mut self.eff);
        self.cells = model.baked.cells_at(r, phase);
        self.pair_cells =
            takes_pairs(model, self.effective()).then(|| model.pair_points[0].cells_at(r, phase));
    }

    /// The styles and their weights.
    #[inline]
    pub(crate) fn effective(&self) -> &[(usize, f64)] {
        &self.eff[..self.n]
    }

    /// Fetch the table cells the plan reads: those of every style of the mix (and of the
    /// mix a morph starts from) and of their pairs' tables.
    #[inline]
    pub(crate) fn prefetch(&self, model: &CharacterModel) {
        let eff = self.effective();
        for &(k, _) in eff {
            model
                .style(k)
                .unwrap_or(model)
                .baked
                .grid()
                .prefetch(&self.cells);
        }
        if let Some(pc) = &self.pair_cells {
            for (q, &(k, _)) in eff.iter().enumerate() {
                for &(l, _) in &eff[q + 1..] {
                    pair_table(model, k, l).prefetch(pc);
                }
            }
        }
    }
}

/// Whether a blend of the styles of `eff` (weights at one moment) takes its contact points
/// from the weighted sum and the pair corrections (module docs of `style`): two or three
/// styles of a model that has pair tables.
#[inline]
fn takes_pairs(model: &CharacterModel, eff: &[(usize, f64)]) -> bool {
    (2..=3).contains(&eff.len())
        && !model.pair_points.is_empty()
        && eff.iter().all(|e| e.0 < model.style_count())
}

/// The pair correction table of styles `k` and `l` (either order, `k != l`, both styles of
/// a model with pair tables).
#[inline]
fn pair_table(model: &CharacterModel, k: usize, l: usize) -> &CellGrid {
    let (a, b) = (k.min(l), k.max(l));
    &model.pair_points[crate::model::pair_index(a, b, model.style_count())]
}

/// A character of a model of several styles: its pose as the weighted sum of its styles'
/// tables at its phase, and its contact points where that pose puts them (pair corrections
/// or forward kinematics, module docs of `style`), as `plan` (made at this `phase`) reads
/// them; returns the style with the largest weight (whose gait table gives the flight
/// height), the weighted heading rate, and the points that may support the
/// body: those of the feet that every style of weight >= 1/4 has on the ground at this
/// phase (the heaviest style's when they share none). Kept out of line so that the
/// one-style path of the crowd's update stays small.
#[inline(never)]
pub(crate) fn blend_styles<'a>(
    model: &'a CharacterModel,
    plan: &BlendPlan,
    phase: f64,
    rotations_rad: &mut [f64],
    rel: &mut [f64],
) -> (&'a CharacterModel, f64, u8) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        #[allow(unsafe_code)]
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { blend_styles_avx2(model, plan, phase, rotations_rad, rel) };
    }
    blend_styles_impl(model, plan, phase, rotations_rad, rel)
}

/// [`blend_styles`] compiled for AVX2: the same operations in the same order (no fused
/// multiply-adds), so the same bits, with more values per instruction where the compiler
/// vectorises (the styles' table reads, the legs' sines and cosines). Only blends take it:
/// with the one-style path compiled so too, one style ran 13-20 % slower (measured).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn blend_styles_avx2<'a>(
    model: &'a CharacterModel,
    plan: &BlendPlan,
    phase: f64,
    rotations_rad: &mut [f64],
    rel: &mut [f64],
) -> (&'a CharacterModel, f64, u8) {
    blend_styles_impl(model, plan, phase, rotations_rad, rel)
}

#[inline(always)]
fn blend_styles_impl<'a>(
    model: &'a CharacterModel,
    plan: &BlendPlan,
    phase: f64,
    rotations_rad: &mut [f64],
    rel: &mut [f64],
) -> (&'a CharacterModel, f64, u8) {
    let eff = plan.effective();
    let n = eff.len();
    let phase_cycles = cycle_fraction(phase);
    let style_of = |k: usize| model.style(k).unwrap_or(model);
    // Every style's table has one layout (one skeleton, the same contact points): the cells
    // are found once (in the plan). The points of a blend of two or three styles: the
    // weighted sum of theirs plus the pair corrections. Of a larger blend (a morph between
    // mixes), or without pair tables: the walk of the blended angles (so only the angles
    // are read).
    let c = &plan.cells;
    let walk = n > 1 && plan.pair_cells.is_none() && model.leg_fk.can_walk();
    for (q, &(k, w)) in eff.iter().enumerate() {
        let grid = style_of(k).baked.grid();
        if walk {
            grid.weighted_into(c, w, q > 0, rotations_rad, &mut []);
        } else {
            // One style of weight 1 gets exactly its own lookup's values (`1.0 * x` is `x`).
            grid.weighted_into(c, w, q > 0, rotations_rad, rel);
        }
    }
    // The blended angles put the feet where their own forward kinematics says, not at the
    // weighted sum of the styles' points (which the support and the clearance would pin):
    // to second order, `P(sum w_k a_k) = sum w_k P(a_k) + 4 sum_{k<l} w_k w_l C_kl`.
    if let Some(pc) = &plan.pair_cells {
        for (q, &(k, wk)) in eff.iter().enumerate() {
            for &(l, wl) in &eff[q + 1..] {
                pair_table(model, k, l).weighted_into(pc, 4.0 * wk * wl, true, rel, &mut []);
            }
        }
    } else if walk {
        model.leg_fk.points_into(rotations_rad, rel);
    }
    let mut rate = 0.0;
    let (mut dominant, mut top) = (model, f64::NEG_INFINITY);
    let mut shared = u8::MAX;
    for &(k, w) in eff {
        let sm = style_of(k);
        if w >= 0.25 {
            shared &= sm.support_mask(phase_cycles);
        }
        rate += w * sm.heading_rate_rad_per_cycle;
        if w > top {
            top = w;
            dominant = sm;
        }
    }
    let own = dominant.support_mask(phase_cycles);
    let mask = if shared == 0 || shared == u8::MAX {
        own
    } else {
        shared
    };
    (dominant, rate, mask)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::style::StyleMix;

    /// The blend job alone, on the small golden model of two styles: a pure style reads its
    /// own table exactly, and a blend's angles are the weighted sum of its styles' (the
    /// weights normalised), its support the heavier style's or the shared one.
    #[test]
    fn the_blend_is_the_weighted_sum_of_its_styles() {
        let model = crate::model::repository_model("tests/golden/model_v2.primo.json");
        assert_eq!(model.style_count(), 2);
        let nc = model.rotation_channels();
        let np = model.points.len();
        let mut cell = vec![0.0; model.baked.width()];
        let (mut rot, mut rel) = (vec![0.0; nc], vec![0.0; 3 * np]);
        let mut own = vec![vec![0.0; nc]; 2];
        for k in 0..40 {
            let (r, phase) = (0.9 + 0.005 * k as f64, -3.0 + 0.15 * k as f64);
            for (s, o) in own.iter_mut().enumerate() {
                let style = model.style(s).unwrap();
                style.baked.lookup_polar(r, phase, &mut cell);
                o.copy_from_slice(&cell[..nc]);
                let st = StyleState::pure(s);
                let plan = BlendPlan::new(&model, &st, 0.0, r, phase);
                let (dominant, _, _) = blend_styles(&model, &plan, phase, &mut rot, &mut rel);
                assert!(std::ptr::eq(dominant, style), "style {s}");
                assert_eq!(rot, *o, "pure style {s} at {k}");
            }
            let mix = StyleMix::new(&[(0, 0.3), (1, 0.7)]).unwrap();
            let st = StyleState {
                from: mix,
                to: mix,
                start_secs: 0.0,
                duration_secs: 0.0,
            };
            let plan = BlendPlan::new(&model, &st, 0.0, r, phase);
            let (dominant, _, mask) = blend_styles(&model, &plan, phase, &mut rot, &mut rel);
            assert!(std::ptr::eq(dominant, model.style(1).unwrap()));
            for c in 0..nc {
                let want = 0.3 * own[0][c] + 0.7 * own[1][c];
                assert!(
                    (rot[c] - want).abs() < 1e-12,
                    "channel {c}: {} vs {want}",
                    rot[c]
                );
            }
            let cycles = cycle_fraction(phase);
            let shared = model.support_mask(cycles) & model.style(1).unwrap().support_mask(cycles);
            let heavier = model.style(1).unwrap().support_mask(cycles);
            assert!(
                mask == shared || (shared == 0 && mask == heavier),
                "{mask} at {k}"
            );
        }
    }
}
