"""primo: movement primitives from motion capture, for crowds whose coordination is provably
stable (Park, Mukovskiy, Slotine & Giese). Python bindings of the Rust crates: numpy arrays
in and out, primo's errors as :class:`PrimoError` (a ``ValueError``) or ``FileNotFoundError``.

    import primo
    model = primo.train("data/sample_walk.bvh")
    crowd = primo.Crowd([model], graph="ring", n=8, k=0.5)
    crowd.step(1 / 60, frames=600)
    poses = crowd.poses()          # characters x rotation channels, radians
"""

from ._primo import (
    Bvh,
    Crowd,
    Decomposition,
    Model,
    PrimoError,
    __version__,
    arbitration_bounds,
    decompose,
    load_model,
    parse_bvh,
    play_sequence,
    read_bvh,
    stability,
    sync_rate,
    train,
)

__all__ = [
    "Bvh",
    "Crowd",
    "Decomposition",
    "Model",
    "PrimoError",
    "__version__",
    "arbitration_bounds",
    "decompose",
    "load_model",
    "parse_bvh",
    "play_sequence",
    "read_bvh",
    "stability",
    "sync_rate",
    "train",
]
