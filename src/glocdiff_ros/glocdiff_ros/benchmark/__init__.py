"""The benchmark: methods, the episode loop (core.loop, as the nodes run it), metrics, logs,
tables and plots; `glocdiff eval` drives it."""
