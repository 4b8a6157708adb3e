"""Batches of runs: compare, sweep and the engines that run them."""

WORLDS = 16  # runs a worker steps side by side by default (--worlds): the worlds of one loop
