"""Type stubs of primo (the extension module primo._primo, re-exported here).

Conventions: angles are radians everywhere except BVH files and BVH rows (degrees); times are
seconds (``*_secs``); lengths are the clip's unit (centimetres unless stated). Arrays are
float64 numpy arrays. primo's errors raise :class:`PrimoError` (a ``ValueError``) with
primo's own message, or ``FileNotFoundError`` for a missing file.
"""

import os
from typing import Any, List, Literal, Optional, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, os.PathLike[str]]
FloatArray = npt.NDArray[np.float64]
ArrayLike = npt.ArrayLike

class PrimoError(ValueError):
    """An error reported by primo: malformed input (BVH, model or events text), an impossible
    parameter (named as in primo's library API), a clip without a clear period, a primitive
    below the quality gate, ... The message is primo's own."""

class PreparedCurves(TypedDict):
    """What :meth:`Bvh.prepared_curves` returns."""

    curves: FloatArray
    """frames x channels, radians (the moving rotation channels of the span)."""
    channels: list[str]
    frame_time_secs: float
    span_start_secs: float
    span_end_secs: float
    period_secs: Optional[float]
    cycles: Optional[int]
    span_score: Optional[float]

class Bvh:
    """A BVH clip (immutable). Angles are degrees in the file and radians in every curve this
    class returns; lengths are in the file's unit."""

    @property
    def joints(self) -> list[str]:
        """Joint names, in file (hierarchy) order: a parent precedes its children."""
    @property
    def parents(self) -> list[Optional[int]]:
        """Parent index of every joint (``None`` for a root)."""
    @property
    def offsets(self) -> FloatArray:
        """Every joint's OFFSET (joints x 3), a new array."""
    @property
    def channels(self) -> list[str]:
        """Every motion column's name, ``JOINT.Xrotation``, ``JOINT.Yposition``, ..."""
    @property
    def rotation_channels(self) -> list[str]:
        """The rotation channels' names, in the column order of :meth:`rotation_curves`."""
    @property
    def frames(self) -> int: ...
    def __len__(self) -> int:
        """The number of frames."""
    @property
    def frame_time_secs(self) -> float:
        """Seconds between frames (the file's ``Frame Time``)."""
    @property
    def duration_secs(self) -> float: ...
    @property
    def name(self) -> str:
        """The clip's name (its file name)."""
    @property
    def up_axis(self) -> Literal["y", "z"]:
        """The vertical axis, detected from the legs of the rest skeleton."""
    @property
    def unit(self) -> Literal["cm", "m", "in"]: ...
    @property
    def warnings(self) -> list[str]:
        """What the reader tolerated (a frame count that disagrees with the rows, ...)."""
    @property
    def motion(self) -> FloatArray:
        """The motion rows as in the file (frames x channels; degrees and the length unit): a
        read-only view of the clip's memory, not a copy."""
    def rotation_curves(self) -> FloatArray:
        """frames x rotation channels, radians, unwrapped over time. A new array."""
    def world_positions(self) -> FloatArray:
        """frames x joints x 3: every joint's world position by forward kinematics. A new
        array."""
    def times_secs(self) -> FloatArray:
        """Frame times from the first frame, seconds."""
    def write(self, path: PathLike, *, decimals: int = 6, portable: bool = False) -> None:
        """Write the clip as BVH atomically (a temporary file, then a rename). ``portable``:
        position channels on the root only, root OFFSET 0 (what ``primo convert`` writes
        unless ``--keep-channels``)."""
    def prepared_curves(
        self,
        mode: Literal["periodic", "linear"] = "periodic",
        *,
        start_secs: Optional[float] = None,
        end_secs: Optional[float] = None,
        period_secs: Optional[float] = None,
    ) -> PreparedCurves:
        """The curves ``primo decompose`` fits, prepared as it and ``primo train`` do (T-pose
        frame dropped, Y-up, heading out, moving channels; in periodic mode the span of
        whole cycles). ``decompose(d["curves"], d["frame_time_secs"])`` equals ``primo
        decompose``."""

def read_bvh(path: PathLike) -> Bvh:
    """Read a BVH file. A malformed file raises :class:`PrimoError` naming the file, line
    and column; a missing one ``FileNotFoundError``."""

def parse_bvh(data: Union[str, bytes], name: str = "<text>") -> Bvh:
    """Parse BVH text; ``name`` is the clip's name in messages."""

class Decomposition:
    """An anechoic decomposition ``x_i(t) = m_i + sum_j w_ij s_j(t - tau_ij)`` (immutable).
    The arrays are read-only views of the fit's own memory (no copies); they stay valid
    after the Decomposition is gone."""

    @property
    def sources(self) -> FloatArray:
        """frames x sources, unit variance."""
    @property
    def weights(self) -> FloatArray:
        """channels x sources."""
    @property
    def delays_secs(self) -> FloatArray:
        """channels x sources, seconds."""
    @property
    def means(self) -> FloatArray:
        """channels."""
    @property
    def vaf(self) -> float:
        """Variance accounted for over all channels (1 is a perfect fit)."""
    @property
    def channel_vaf(self) -> FloatArray: ...
    @property
    def frame_time_secs(self) -> float: ...
    @property
    def mode(self) -> Literal["periodic", "linear"]: ...
    @property
    def iterations(self) -> int: ...
    @property
    def converged(self) -> bool: ...
    @property
    def stop_reason(self) -> Literal["converged", "max_iterations", "solver_stopped"]: ...
    @property
    def last_relative_change(self) -> Optional[float]: ...
    def reconstruct(self) -> FloatArray:
        """The model's reconstruction (frames x channels). A new array."""
    def sources_at(self, times_secs: Sequence[float]) -> FloatArray:
        """Every source at the given times: len(times) x sources."""

def decompose(
    curves: ArrayLike,
    frame_time_secs: float,
    sources: int = 3,
    mode: Literal["periodic", "linear"] = "periodic",
    *,
    restarts: int = 0,
    seed: int = 1,
    channel_starts: Optional[int] = None,
    period_secs: Optional[float] = None,
    cycles: Optional[int] = None,
    max_iterations: int = 100,
) -> Decomposition:
    """Anechoic source separation of ``curves`` (frames x channels, radians), as ``primo
    decompose`` fits. The GIL is released while fitting."""

class TrainReport(TypedDict, total=False):
    """:attr:`Model.report`: the keys of ``primo train --json``."""

    model: Optional[str]
    period_secs: float
    detected_period_secs: float
    period_strength: Optional[float]
    period_candidates: list[dict[str, Any]]
    cycles: int
    span_secs: list[float]
    span_score: float
    vaf_sources: float
    vaf_primitive: float
    support_vectors: int
    rms_error_deg: float
    channels_used: int
    vaf_mean_cycle: float
    vaf_mean_cycle_fixed: float
    cycle_vaf: list[float]
    dropped_tpose_frame: bool
    converted_from_z_up: bool
    floor_slope_deg: float
    floor_height: float
    speed_per_sec: float
    planted_speed_per_sec: float
    heading_rate_rad_per_cycle: float
    svr: list[dict[str, float]]
    feet: list[str]
    reexpressed_joints: list[dict[str, str]]

class Model:
    """A learned movement primitive (a validated model file), ready to play in a
    :class:`Crowd`."""

    @staticmethod
    def from_json(text: str) -> Model:
        """Build a model from model-file JSON text (validated)."""
    def save(self, path: PathLike) -> None:
        """Write the model file atomically: the bytes ``primo train -o`` writes."""
    def to_json(self) -> str: ...
    @property
    def report(self) -> TrainReport:
        """The training report (``primo train --json``'s keys; ``model`` is the path last
        saved to or loaded from). A loaded model has the keys its file holds (period, cycles,
        span, VAFs, support vectors, RMS error, root motion, feet, re-expressed joints); the
        period search's and the preparation's figures exist only where it was trained."""
    @property
    def period_secs(self) -> float: ...
    @property
    def omega_rad_per_sec(self) -> float: ...
    @property
    def n_sources(self) -> int: ...
    @property
    def joints(self) -> list[str]: ...
    @property
    def channels(self) -> list[str]:
        """The rotation channels the model drives, ``JOINT.Xrotation``."""
    @property
    def format_version(self) -> int: ...
    def joint_angles(self, phases_rad: Sequence[float]) -> FloatArray:
        """Joint angles (radians) on the limit cycle at these phases: len x channels."""

def train(
    path_or_paths: Union[PathLike, Bvh, Sequence[Union[PathLike, Bvh]]],
    *,
    n_sources: int = 3,
    start_secs: Optional[float] = None,
    end_secs: Optional[float] = None,
    period_secs: Optional[float] = None,
    feet: Optional[tuple[str, str]] = None,
    samples_per_cycle: int = 64,
    kernel_eps_grid: Sequence[float] = ...,
    c_grid: Sequence[float] = ...,
    loss_eps_grid: Sequence[float] = ...,
    min_std_rad: float = 1e-3,
    min_vaf: float = 0.8,
    max_cycle_stretch: float = 0.15,
    max_heading_variation_rad: float = ...,
    max_turn_rad_per_cycle: float = ...,
    period: Optional[dict[str, Any]] = None,
) -> Model:
    """Learn a movement primitive from one clip, as ``primo train`` does (keywords are
    ``primo_learn::TrainParams`` fields; errors name them). A list must hold exactly one
    clip for now: training on several clips is not supported yet (:class:`PrimoError`)."""

def load_model(path: PathLike, behaviour: Optional[str] = None) -> Model:
    """Read a model file; another format version raises :class:`PrimoError` naming both.
    A character set (``primo train --behaviour``) gives its behaviour ``behaviour``
    (default: its first gait); a name it does not hold raises naming those it does."""

def play_sequence(
    path: PathLike,
    commands: Sequence[tuple[float, str]],
    *,
    seconds: float = 10.0,
    fps: float = 30.0,
    blend_secs: float = 0.4,
    start: Optional[str] = None,
) -> tuple[Bvh, list[dict[str, Any]]]:
    """Play a character set's behaviours in place as ``commands`` ask (``[(time_secs, name),
    ...]`` in order; names are the set's moves and gestures, or ``"stand"``), chosen by the
    runtime's arbitration, as ``primo play SET --commands`` does. Returns the clip and the
    transitions (``from``, ``to``, ``chosen_secs``, ``began_secs``)."""

def arbitration_bounds(
    *,
    command_rate_per_sec: Optional[float] = None,
    margin: Optional[float] = None,
    blend_secs: Optional[float] = None,
    min_interval_secs: Optional[float] = None,
) -> dict[str, float]:
    """The arbitration's guarantees (``primo arbitrate --json``'s ``bounds``): contraction
    rates, the weights' metric condition, the flicker-free frequency, the latency."""

class NavigationSummary(TypedDict):
    radius: float
    goals: int
    goals_reached: int
    min_distance: Optional[float]

class Crowd:
    """A group of characters on coupled Hopf oscillators, each playing a learned primitive.
    :meth:`step` runs in Rust with the GIL released."""

    def __init__(
        self,
        models: Union[Model, PathLike, Sequence[Union[Model, PathLike]]],
        graph: Optional[str] = None,
        n: Optional[int] = None,
        k: Optional[float] = None,
        leader_alpha: Optional[float] = None,
        *,
        scenario: Optional[Literal["circle", "crossing", "follow-path"]] = None,
        radius: Optional[float] = None,
        seed: int = 1,
        events: Optional[str] = None,
        initial_phases_rad: Optional[Sequence[float]] = None,
        omega_scale: Optional[Sequence[float]] = None,
        spacing: Optional[float] = None,
        formation: Optional[Literal["line", "grid"]] = None,
        positions: Optional[Sequence[tuple[float, float]]] = None,
        heading_rad: Optional[float] = None,
        headings_rad: Optional[Sequence[float]] = None,
        max_turn_rate_rad_per_sec: Optional[float] = None,
        parallel: bool = True,
    ) -> None:
        """``graph``: "all" (default), "chain", "ring", "star" or an edge-list file; ``n``:
        group members (the leader, with ``leader_alpha``, comes on top: ``len == n + 1``);
        ``k`` defaults to 1, ``spacing`` to 100 model units, ``formation`` to "line",
        ``heading_rad`` to 0, ``max_turn_rate_rad_per_sec`` to pi/2.

        ``scenario``: a navigation scenario of ``primo simulate --scenario``; it sets the
        graph, leader and start placement (so those parameters are refused), ``n`` counts
        every character (the leader included), ``k`` overrides its gain and ``radius``
        (model units) the avoidance radius."""
    def step(self, frame_time_secs: float, frames: int = 1) -> None:
        """Advance ``frames`` frames of ``frame_time_secs`` each (GIL released)."""
    def navigation(self) -> Optional[NavigationSummary]:
        """What the navigation measured so far (``primo simulate --scenario --json``'s
        ``radius``, ``goals``, ``goals_reached``, ``min_distance``); ``None`` without a
        scenario."""
    def arrival_secs(self) -> FloatArray:
        """When each character reached its goal, seconds (NaN: not yet or no goal)."""
    def set_waypoints(self, i: int, waypoints: Sequence[tuple[float, float]]) -> None:
        """Send character ``i`` along new ``(x, z)`` waypoints (the last is its goal)."""
    def poses(self, out: Optional[FloatArray] = None) -> FloatArray:
        """len(crowd) x channels rotation angles (radians; NaN-padded for shorter models).
        A copy (each character's pose lives in its own buffer): a new float64 array, or
        ``out`` (float64 or float32, C-contiguous, that shape) filled in place and returned,
        allocating nothing for float64."""
    def root_positions(self, out: Optional[FloatArray] = None) -> FloatArray:
        """len(crowd) x 3 pelvis positions in the world; ``out`` as in :meth:`poses`."""
    def local_transforms(
        self, out: Optional[FloatArray] = None, units: str = "model"
    ) -> FloatArray:
        """Every character's local transforms on its bind skeleton (float32, one row per
        joint of every character, character ``i``'s from :meth:`joint_start`): ``x y z``
        then the quaternion ``x y z w``; lengths in model units or ``units="metres"``;
        ``out`` a float32 array of that shape, filled in place."""
    def root_motion(self, units: str = "model") -> FloatArray:
        """len(crowd) x 4 float32: each character's displacement over the last step in its
        frame before it, then its turn about +Y (radians)."""
    def set_root_motion(self, mode: str) -> None:
        """``"integrated"`` (primo moves the characters) or ``"reported"`` (your engine does,
        by :meth:`root_motion`; outputs relative to each character's frame)."""
    def joint_start(self, i: int) -> int:
        """Character ``i``'s first row in :meth:`local_transforms`."""
    def teleport(self, i: int, x: float, z: float, heading_rad: Optional[float] = None) -> None:
        """Put character ``i`` at ``(x, z)`` (turned to ``heading_rad``); its held feet move
        with it."""
    def add_character(
        self,
        x: float,
        z: float,
        heading_rad: float = 0.0,
        model: int = 0,
        style: Optional[str] = None,
        phase_rad: Optional[float] = None,
        omega_scale: float = 1.0,
        behaviour: Optional[str] = None,
    ) -> int:
        """Add a character between steps; returns its handle (stable while others join and
        leave). It joins the coupling graph before the leader."""
    def remove_character(self, id: int) -> None:
        """Remove the character with handle ``id`` (not the group's last member)."""
    def index_of(self, id: int) -> Optional[int]:
        """The index now of the character with handle ``id``, or None once it left."""
    def ids(self) -> List[int]:
        """Every character's handle, in index order."""
    def headings(self) -> FloatArray:
        """Every character's heading, radians about +Y."""
    def phases(self) -> FloatArray:
        """Every character's oscillator phase, radians in (-pi, pi]."""
    def dispersion(self) -> float:
        """Kuramoto dispersion of the group members (leader excluded)."""
    @property
    def time_secs(self) -> float: ...
    def apply(self, event: str) -> None:
        """Schedule events-file lines (``TIME ACTION ...``; TIME may be ``now``), e.g.
        ``"now perturb 2 90deg over 0"``, ``"12.0 coupling off"``, ``"15.0 k 0.2"``, a style
        switch ``"now all run"`` or a ``play`` of an overlay."""
    def add_overlay(self, name: str, model: Model) -> None:
        """Give the crowd a gesture or a move played once (e.g. ``primo.load_model(set,
        "wave")``) that its characters can play over their arms (:meth:`play`)."""
    def add_overlays(self, path: PathLike) -> list[str]:
        """Every gesture and move of the character set at ``path`` as overlays; their names."""
    def play(self, i: int, name: str, hold_secs: float = 0.0) -> None:
        """Character ``i`` plays overlay ``name`` over its arms from now (a gesture's loop held
        for ``hold_secs``), walking or standing on as before."""
    def command(self, i: int, name: str) -> None:
        """Ask character ``i`` for ``name`` (``"gait"`` or an overlay) from now on, through
        its arbitration (fast flips start nothing)."""
    def hold_standing(self, i: int, hold: bool) -> None:
        """Hold character ``i`` standing (it stops where it is) or let it go."""
    def behaviour_weights(self, i: int) -> Optional[dict[str, float]]:
        """Character ``i``'s behaviour weights (its arbitration's state), or ``None``."""
    def selected_behaviour(self, i: int) -> Optional[str]:
        """The behaviour character ``i``'s arbitration has selected, or ``None``."""
    def playing(self, i: int) -> Optional[str]:
        """The overlay character ``i`` plays now, or ``None``."""
    @property
    def overlays(self) -> list[str]:
        """The overlays added (:meth:`add_overlay`)."""
    def style_names(self, i: int = 0) -> list[str]:
        """The style names of character ``i``'s model (e.g. ``["walk", "run"]``)."""
    def style_weights(self, i: int) -> dict[str, float]:
        """Character ``i``'s style weights now."""
    def morph_style(self, style: str, over_secs: float = 1.0, index: Optional[int] = None) -> None:
        """Turn character ``index`` (every one when ``None``) to ``style`` (``"run"`` or
        ``"walk=0.5,run=0.5"``) over ``over_secs`` from now (a walk turns into a run)."""
    def set_cadence(self, cadence: Union[float, Sequence[float]], index: Optional[int] = None) -> None:
        """Cadence input (1 = the clip's; 0.75..1.25, others are refused); refused with
        navigation."""
    def set_heading(
        self, heading_rad: Union[None, float, Sequence[float]], index: Optional[int] = None
    ) -> None:
        """Heading to turn towards (radians about +Y); ``None`` clears it; refused with
        navigation."""
    def bvh_row(self, i: int) -> FloatArray:
        """Character ``i``'s BVH motion row (degrees), what ``primo simulate`` writes."""
    def world_positions(self, i: int) -> FloatArray:
        """Character ``i``'s joint world positions (joints x 3)."""
    @property
    def joints(self) -> list[str]:
        """Joint names of the skeleton every character plays (``PrimoError`` when the
        characters play different skeletons: see :meth:`character_joints`)."""
    @property
    def channels(self) -> list[str]:
        """The names of :meth:`poses`'s columns, as :attr:`Model.channels` (``PrimoError``
        when the characters play different skeletons: see :meth:`character_channels`)."""
    def character_joints(self, i: int = 0) -> list[str]: ...
    def character_channels(self, i: int = 0) -> list[str]:
        """The names of :meth:`poses`'s columns for character ``i``."""
    def is_leader(self, i: int) -> bool: ...
    def copy(self) -> Crowd:
        """A copy in the current state (steps exactly as this one would)."""
    def __len__(self) -> int: ...

def stability(
    graph: str,
    n: Optional[int] = None,
    k: Optional[float] = None,
    *,
    mu: float = 1.0,
    leader_alpha: Optional[float] = None,
    leader_targets: Optional[Sequence[int]] = None,
) -> dict[str, Any]:
    """Contraction bounds: the dict ``primo stability --json`` prints."""

def sync_rate(
    graph: str,
    n: Optional[int] = None,
    k: Optional[float] = None,
    *,
    leader_alpha: Optional[float] = None,
    trials: int = 100,
    seconds: float = 20.0,
    seed: int = 1,
    mu: float = 1.0,
    omega_rad_per_sec: float = ...,
    step_secs: float = 0.005,
    sample_secs: float = 0.01,
    average: Literal["r", "log-r"] = "r",
    curves: bool = False,
) -> dict[str, Any]:
    """Measured synchronisation rate: the dict ``primo sync-rate --json`` prints (with
    ``curves=True`` also the averaged curves as arrays)."""
