"""Ray, for `glocdiff eval --ray` and `glocdiff dataset --ray`: the only module that imports it.

A job (an evaluation scene, a training world) becomes one Ray task needing one CPU; the
driver gets the results back in the order it submitted them and writes the logs and chunks
itself, as it does without Ray. `start("local")` starts a cluster on this machine, on
loopback, with no dashboard and no usage reporting; any other address joins that cluster
(`ray start --head` on one machine, `ray start --address=...` on the others; every machine
needs this checkout and its environment at the same path)."""
from __future__ import annotations

import os


def start(address: str = "local", num_cpus: int | None = None):
    """Connect to the cluster at `address`, or start a local one (`local`) of num_cpus CPUs."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")          # no reporting home
    import ray

    if ray.is_initialized():
        return
    runtime_env = {"env_vars": {k: os.environ[k] for k in ("MUJOCO_GL", "GLOCDIFF_ROOT", "PYTHONPATH")
                                if k in os.environ}}
    if address in (None, "", "local"):
        ray.init(num_cpus=num_cpus, include_dashboard=False, _node_ip_address="127.0.0.1",
                 log_to_driver=False, configure_logging=False, runtime_env=runtime_env)
    else:
        ray.init(address=address, log_to_driver=False, configure_logging=False, runtime_env=runtime_env)


def ordered_map(fn, jobs, num_cpus: float = 1.0):
    """fn(*job) for every job as Ray tasks; yields the results in the order of `jobs` (each as
    soon as it and those before it are done)."""
    import ray

    remote = ray.remote(num_cpus=num_cpus, max_retries=0)(fn)
    refs = [remote.remote(*job) for job in jobs]
    for ref in refs:
        yield ray.get(ref)


def stop():
    import ray

    if ray.is_initialized():
        ray.shutdown()
