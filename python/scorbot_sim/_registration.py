"""Registers the Gymnasium environments when gymnasium is installed (without it, nothing: the
core package needs only numpy). The entry points are strings, so nothing of
:mod:`scorbot_sim.env` loads until ``gymnasium.make`` asks for it."""

import importlib.util

#: The registered ids: the policy steers, or it corrects a classical law.
DIRECT_ID = "scorbot_sim/ContourTracking-v0"
RESIDUAL_ID = "scorbot_sim/ResidualContourTracking-v0"

if importlib.util.find_spec("gymnasium") is not None:
    import gymnasium

    for _id, _entry in (
        (DIRECT_ID, "scorbot_sim.env:ContourTrackingEnv"),
        (RESIDUAL_ID, "scorbot_sim.env:ResidualContourTrackingEnv"),
    ):
        if _id not in gymnasium.registry:
            gymnasium.register(id=_id, entry_point=_entry)
