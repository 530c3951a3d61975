//! # primo-wasm
//!
//! The runtime in the browser: `primo-runtime` (no training code) compiled for
//! `wasm32-unknown-unknown` behind a small C ABI, driven by the demo viewer's own JavaScript
//! glue (`crates/primo-cli/assets/viewer.html`). No wasm-bindgen: the exports are plain
//! functions of numbers, text goes in through a byte buffer and JSON comes out through
//! another, and per-frame data (points, phases, the dispersion history) is read straight out
//! of the module's memory. Build: `tools/build-wasm.sh` (ARCHITECTURE.md has the decision).
//!
//! ## Calls
//!
//! Text in: `primo_input(len)` returns a pointer to a buffer of `len` bytes; write UTF-8 there,
//! then call the function that reads it. Every call that can fail returns an `i32`: `>= 0` on
//! success, `-1` on error; after either, `primo_output_ptr()` / `primo_output_len()` hold
//! JSON (the result, or `{"error": "..."}` naming the field).
//!
//! | export | reads | writes / returns |
//! |---|---|---|
//! | `primo_api_version()` | | [`API_VERSION`] |
//! | `primo_load_model()` | a `.primo.json` model file, or a character set (its first gait; its gestures and moves become the overlays of crowds that play it) | `{model, clip, period_secs, points, joints, names, parents, capsules, styles, behaviours}`; the id |
//! | `primo_crowd_new()` | a set-up (below) | `{characters, followers, graph, positions_len, models, stability, navigation}` |
//! | `primo_nav_new()` | a navigation scenario (below) | the same |
//! | `primo_navigation()` | | `{goals, goals_reached, min_distance_m, radius_m, arrival_secs}` (`null` without navigation) |
//! | `primo_set_k(k)`, `primo_set_alpha(alpha)` | | the new `stability` |
//! | `primo_perturb(i, angle_rad, duration_secs)` | | (schedules `EventKind::PerturbPhase` now) |
//! | `primo_set_goal(i, x_m, z_m)` | | sends character `i` to that goal (metres; navigation set-ups): it walks there and stands, from standing it starts again |
//! | `primo_set_style(character, duration_secs)` | a style mix, `normal=0.7,exhausted=0.3` or `normal` | sets character `character`'s weights (`character < 0`, e.g. `-1`: every character whose model has several styles) at once (`duration_secs` 0) or morphs to them over `duration_secs`; `{characters, mix}` |
//! | `primo_command(i)` | a behaviour's name: `gait`, or a gesture or move of the set | asks character `i` for it through its arbitration (`primo_runtime::commands`: fast flips start nothing, a gesture's loop holds while selected) |
//! | `primo_hold_standing(i, hold)` | | `hold` 1: character `i` stops where it is and stands until let go (0); a move played while it stands takes its whole body |
//! | `primo_behaviours()` | | `{behaviours, playing, selected, standing, held}`: the names a command takes, per character what it plays (`null`: nothing), what its arbitration selected (`null`: never commanded), whether it stands and whether it is held standing |
//! | `primo_step(frame_time_secs, steps)` | | advances, samples the dispersion every step, updates points |
//! | `primo_rate()` | | `{since_secs, samples, full, fit: {rate_per_sec, offset_secs, window_secs, r_squared, converged}}` |
//! | `primo_sync_rate(trials, seconds)` | | `primo sync-rate`'s measurement of the set-up |
//! | `primo_positions_ptr/len()` | | `f32` x, y, z (metres, +Y up) of every point of every character |
//! | `primo_phases_ptr/len()` | | `f32` phase per character, radians |
//! | `primo_targets_ptr/len()` | | `f32` x, z (metres) per character of the waypoint it walks to now, NaN for none |
//! | `primo_style_weights_ptr/len()` | | `f32` per character [`STYLE_SLOTS`] pairs (style index into its model's `styles`, weight) of its style weights now; unused pairs `(-1, 0)` |
//! | `primo_history_ptr/len()` | | `f64` (time, dispersion) pairs of the last two minutes or more |
//! | `primo_time()`, `primo_dispersion()` | | crowd time (s), dispersion of the members |
//!
//! Points of a character are its joints (hierarchy order), then its End Sites; character
//! `i`'s first point is `characters[i].offset`. `capsules` are `[a, b, t0, t1, radius_m,
//! sole]`: [`primo_gltf::body`]'s capsules, the same ones `primo export --gltf` skins (`sole`
//! 1 for a foot or toe capsule, which the viewer lifts off the floor). `styles` are
//! the model's style names in the file's order (one, the clip's name, for a model of one
//! style).
//!
//! ## The set-up
//!
//! ```json
//! {"models": [0], "graph": "all", "n": 5, "k": 0.6, "leader_alpha": null, "seed": 1,
//!  "spacing_m": 1.2, "formation": "line",
//!  "characters": [{"style": "brisk", "goal": [4.0, 10.0], "path": [[0, 0], [2, 5]]}]}
//! ```
//!
//! `models` lists model ids (character `i` plays `models[i % len]`); `graph` is `all`,
//! `chain`, `ring` or `star`, or an edge list's text (`from to [weight]` lines, indices below
//! `n`; [`primo_dynamics::Graph::from_spec`]); `n` the group size (a leader comes on top, last); `characters`
//! optional extras per character (a style label, a goal, a path on the ground). A character
//! with a path or a goal walks through the path's points and then to the goal
//! ([`primo_runtime::Navigation`], which also keeps characters apart); its `waypoints` and
//! `follow` (the index of the character it follows, or `null`) come back in `characters`.
//! A character's `style` is a mix of its model's styles (`normal=0.7,exhausted=0.3`, or a
//! name alone; [`primo_runtime::StyleMix::parse`]) that it starts with when the model has
//! several styles (a name the model lacks is an error naming `characters[i].style`); with a
//! model of one style it is only a label, carried for the viewer to draw. A style morph
//! (smoothstep in time, `primo_runtime::style`) moves the weights from now on; the page reads
//! them every frame from `primo_style_weights_ptr`. Unknown fields are refused, naming them.
//!
//! ## A navigation scenario
//!
//! ```json
//! {"models": [0], "scenario": "circle", "characters": 24, "k": 0, "seed": 1, "radius_m": 0.3}
//! ```
//!
//! `scenario` is `circle`, `crossing` or `follow-path`
//! ([`primo_runtime::scenario::navigation`]: its start positions, graph, gains and plans);
//! the rest is optional (the scenario's own count and `k`). Each character's description
//! has its `waypoints`, and, with waypoints, a `path` from its start through them and its
//! `goal` (the last), metres; `navigation` is `{scenario, label, radius_m, goals}`.
//!
//! The exported functions keep their state in one thread-local [`App`]; native code and
//! tests use [`App`] directly.
//!
//! The only `unsafe` in this crate is the `#[unsafe(no_mangle)]` attribute on the exports
//! (the workspace denies `unsafe_code`, which counts it): no unsafe blocks, no raw pointer is
//! ever dereferenced on the Rust side.
#![warn(missing_docs)]
#![allow(unsafe_code)]

mod app;
pub mod rate;
pub mod setup;

pub use app::{
    App, HISTORY, MAX_MODELS, MAX_MORPH_SECS, MAX_STEPS_PER_CALL, STYLE_SLOTS, stability_json,
};

use std::cell::RefCell;

/// Version of the exported interface; the page refuses a module of another version.
pub const API_VERSION: u32 = 3;

/// What can go wrong, reported to the page as `{"error": "..."}`.
#[derive(Debug, thiserror::Error)]
pub enum WasmError {
    /// A set-up field or call argument is impossible.
    #[error("{field}: {message}")]
    Setup {
        /// The field or argument.
        field: String,
        /// Why.
        message: String,
    },
    /// No crowd has been built yet.
    #[error("no crowd: call primo_crowd_new first")]
    NoCrowd,
    /// The input buffer is not UTF-8.
    #[error("the input is not UTF-8 text")]
    NotText,
    /// A model file that cannot be read.
    #[error("model: {0}")]
    Model(#[from] primo_model::ModelError),
    /// From the runtime.
    #[error(transparent)]
    Runtime(#[from] primo_runtime::RuntimeError),
    /// From the dynamics.
    #[error(transparent)]
    Dynamics(#[from] primo_dynamics::DynamicsError),
}

#[derive(Default)]
struct State {
    app: App,
    input: Vec<u8>,
    output: String,
}

thread_local! {
    static STATE: RefCell<State> = RefCell::new(State::default());
}

fn with<R>(f: impl FnOnce(&mut State) -> R) -> R {
    STATE.with(|s| f(&mut s.borrow_mut()))
}

/// Run `f` and put its JSON result, or the error, in the output buffer.
fn call(f: impl FnOnce(&mut App, &str) -> Result<serde_json::Value, WasmError>) -> i32 {
    with(|s| {
        let input = std::mem::take(&mut s.input);
        let result = match std::str::from_utf8(&input) {
            Ok(text) => f(&mut s.app, text),
            Err(_) => Err(WasmError::NotText),
        };
        let (code, value) = match result {
            Ok(v) => (0, v),
            Err(e) => (-1, serde_json::json!({ "error": e.to_string() })),
        };
        s.output = value.to_string();
        code
    })
}

/// Put `bytes` in the input buffer: what the page does through [`primo_input`], for native
/// callers and tests.
pub fn write_input(bytes: &[u8]) {
    with(|s| {
        s.input.clear();
        s.input.extend_from_slice(bytes);
    })
}

/// The last call's JSON output as text: what the page reads through [`primo_output_ptr`].
pub fn output() -> String {
    with(|s| s.output.clone())
}

/// [`API_VERSION`].
#[unsafe(no_mangle)]
pub extern "C" fn primo_api_version() -> u32 {
    API_VERSION
}

/// A buffer of `len` bytes for the next call's text input.
#[unsafe(no_mangle)]
pub extern "C" fn primo_input(len: usize) -> *mut u8 {
    with(|s| {
        s.input.clear();
        s.input.resize(len, 0);
        s.input.as_mut_ptr()
    })
}

/// The last call's JSON output.
#[unsafe(no_mangle)]
pub extern "C" fn primo_output_ptr() -> *const u8 {
    with(|s| s.output.as_ptr())
}

/// Length of the last call's JSON output, bytes.
#[unsafe(no_mangle)]
pub extern "C" fn primo_output_len() -> usize {
    with(|s| s.output.len())
}

/// Load the model file in the input buffer.
#[unsafe(no_mangle)]
pub extern "C" fn primo_load_model() -> i32 {
    call(|app, text| app.load_model(text))
}

/// Build the crowd described by the set-up in the input buffer.
#[unsafe(no_mangle)]
pub extern "C" fn primo_crowd_new() -> i32 {
    call(|app, text| app.crowd_new(text))
}

/// Build the navigation scenario described in the input buffer.
#[unsafe(no_mangle)]
pub extern "C" fn primo_nav_new() -> i32 {
    call(|app, text| app.nav_new(text))
}

/// What the navigation has done so far.
#[unsafe(no_mangle)]
pub extern "C" fn primo_navigation() -> i32 {
    call(|app, _| app.navigation())
}

/// The crowd's layout and stability numbers again.
#[unsafe(no_mangle)]
pub extern "C" fn primo_describe() -> i32 {
    call(|app, _| app.describe())
}

/// Set the group gain `k` from now on.
#[unsafe(no_mangle)]
pub extern "C" fn primo_set_k(k: f64) -> i32 {
    call(|app, _| app.set_k(k))
}

/// Set the leader's gain from now on.
#[unsafe(no_mangle)]
pub extern "C" fn primo_set_alpha(alpha: f64) -> i32 {
    call(|app, _| app.set_alpha(alpha))
}

/// Rotate character `i`'s phase by `angle_rad` over `duration_secs`, from now.
#[unsafe(no_mangle)]
pub extern "C" fn primo_perturb(i: u32, angle_rad: f64, duration_secs: f64) -> i32 {
    call(|app, _| {
        app.perturb(i as usize, angle_rad, duration_secs)
            .map(|()| serde_json::json!({}))
    })
}

/// Send character `i` to the goal `(x_m, z_m)` (metres): it walks there and stands (from
/// standing, it starts again).
#[unsafe(no_mangle)]
pub extern "C" fn primo_set_goal(i: u32, x_m: f64, z_m: f64) -> i32 {
    call(|app, _| {
        app.set_goal(i as usize, x_m, z_m)
            .map(|()| serde_json::json!({}))
    })
}

/// Set or morph a character's style weights (`character < 0`: every character whose model
/// has several styles) to the mix in the input buffer, over `duration_secs` (0: at once).
#[unsafe(no_mangle)]
pub extern "C" fn primo_set_style(character: i32, duration_secs: f64) -> i32 {
    call(|app, text| app.set_style(usize::try_from(character).ok(), text, duration_secs))
}

/// Ask character `i` for the behaviour named in the input buffer (`gait`, or a gesture or
/// move of a character set the crowd plays) through its arbitration.
#[unsafe(no_mangle)]
pub extern "C" fn primo_command(i: u32) -> i32 {
    call(|app, text| {
        app.command(i as usize, text)
            .map(|()| serde_json::json!({}))
    })
}

/// Hold character `i` standing where it is (`hold` 1) or let it walk on (0).
#[unsafe(no_mangle)]
pub extern "C" fn primo_hold_standing(i: u32, hold: u32) -> i32 {
    call(|app, _| {
        app.hold_standing(i as usize, hold != 0)
            .map(|()| serde_json::json!({}))
    })
}

/// Per character what it plays and what its arbitration selected; the behaviours' names.
#[unsafe(no_mangle)]
pub extern "C" fn primo_behaviours() -> i32 {
    call(|app, _| app.behaviours())
}

/// Advance `steps` frames of `frame_time_secs` each.
#[unsafe(no_mangle)]
pub extern "C" fn primo_step(frame_time_secs: f64, steps: u32) -> i32 {
    with(|s| match s.app.step(frame_time_secs, steps) {
        Ok(()) => 0,
        Err(e) => {
            s.output = serde_json::json!({ "error": e.to_string() }).to_string();
            -1
        }
    })
}

/// The live decay rate.
#[unsafe(no_mangle)]
pub extern "C" fn primo_rate() -> i32 {
    call(|app, _| Ok(app.rate()))
}

/// `primo sync-rate` for the crowd's set-up.
#[unsafe(no_mangle)]
pub extern "C" fn primo_sync_rate(trials: u32, seconds: f64) -> i32 {
    call(|app, _| app.sync_rate(trials as usize, seconds))
}

/// Every point's position, `f32` x, y, z.
#[unsafe(no_mangle)]
pub extern "C" fn primo_positions_ptr() -> *const f32 {
    with(|s| s.app.positions().as_ptr())
}

/// Number of `f32` values at [`primo_positions_ptr`].
#[unsafe(no_mangle)]
pub extern "C" fn primo_positions_len() -> usize {
    with(|s| s.app.positions().len())
}

/// Every character's phase, `f32` radians.
#[unsafe(no_mangle)]
pub extern "C" fn primo_phases_ptr() -> *const f32 {
    with(|s| s.app.phases().as_ptr())
}

/// Number of phases.
#[unsafe(no_mangle)]
pub extern "C" fn primo_phases_len() -> usize {
    with(|s| s.app.phases().len())
}

/// Every character's current waypoint, `f32` x, z metres (NaN: none).
#[unsafe(no_mangle)]
pub extern "C" fn primo_targets_ptr() -> *const f32 {
    with(|s| s.app.targets().as_ptr())
}

/// Number of `f32` values at [`primo_targets_ptr`] (twice the characters).
#[unsafe(no_mangle)]
pub extern "C" fn primo_targets_len() -> usize {
    with(|s| s.app.targets().len())
}

/// Every character's style weights, `f32` (style index, weight) pairs, [`STYLE_SLOTS`] per
/// character.
#[unsafe(no_mangle)]
pub extern "C" fn primo_style_weights_ptr() -> *const f32 {
    with(|s| s.app.style_weights().as_ptr())
}

/// Number of `f32` values at [`primo_style_weights_ptr`] (`2 STYLE_SLOTS` per character).
#[unsafe(no_mangle)]
pub extern "C" fn primo_style_weights_len() -> usize {
    with(|s| s.app.style_weights().len())
}

/// The dispersion history, `f64` (time, dispersion) pairs.
#[unsafe(no_mangle)]
pub extern "C" fn primo_history_ptr() -> *const f64 {
    with(|s| s.app.history().as_ptr())
}

/// Number of `f64` values at [`primo_history_ptr`] (twice the samples).
#[unsafe(no_mangle)]
pub extern "C" fn primo_history_len() -> usize {
    with(|s| s.app.history().len())
}

/// Crowd time, seconds.
#[unsafe(no_mangle)]
pub extern "C" fn primo_time() -> f64 {
    with(|s| s.app.time_secs())
}

/// Dispersion of the group members now.
#[unsafe(no_mangle)]
pub extern "C" fn primo_dispersion() -> f64 {
    with(|s| s.app.dispersion())
}
