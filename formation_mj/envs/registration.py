"""The Gymnasium ids `formation_mj/...` (`gymnasium.make("formation_mj/TriangleLine-v0")`, or
`gymnasium.make_vec(..., vectorization_mode="vector_entry_point")` for `FollowerVectorEnv`)."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

FOLLOWER = "formation_mj.envs.follower:FollowerEnv"
VECTOR = "formation_mj.envs.vector:FollowerVectorEnv"

# id -> FollowerEnv's keyword arguments: a diff-drive, an omni and a car-like task
IDS: dict[str, dict] = {
    "formation_mj/Follower-v0": {},
    "formation_mj/TriangleLine-v0": {"scenario": "triangle_line", "agent": "f1", "action": "velocity"},
    "formation_mj/TriangleLineTorque-v0": {"scenario": "triangle_line", "agent": "f1", "action": "wheel_torque"},
    "formation_mj/OmniWedgeLine-v0": {"scenario": "omni_wedge_line", "agent": "f1", "action": "velocity"},
    "formation_mj/CarlikePair-v0": {"scenario": "seed003_type11_pair", "agent": "c2", "action": "velocity"},
}


def register_envs() -> None:
    """Register every id of `IDS` (once)."""
    for env_id, kwargs in IDS.items():
        if env_id not in registry:
            register(env_id, entry_point=FOLLOWER, vector_entry_point=VECTOR, kwargs=kwargs)
