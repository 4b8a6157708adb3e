"""The safety filter: control barrier functions that change a law's command as little as possible
so that robots keep a safe distance from each other, the obstacles and the walls
(docs/safety-filter.md). `points` maps each robot's command to its barrier point, `barriers`
writes the constraints, `qp` solves the quadratic program, `world_filter` filters one world's
commands (with the fallback), `screen` checks all a loop's worlds at once first, `report` sums up
what it did. No MuJoCo."""
