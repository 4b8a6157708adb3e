"""Learning interfaces over the stepping `Simulation` (docs/environments.md): a Gymnasium
`FollowerEnv` and `FollowerVectorEnv`, a PettingZoo `parallel_env` and a `dm_env` environment.

Importing this package imports Gymnasium and registers the ids `formation_mj/...`
(`gymnasium.make("formation_mj/TriangleLine-v0")`); `import formation_mj` imports none of it
(the `rl` extra: `pip install formation-mj[rl]`).
"""

from formation_mj.envs.registration import register_envs

register_envs()
