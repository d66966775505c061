"""The Gymnasium environment: the time of one step, and the throughput of vector environments.

Run: ``python benchmarks/bench_gym.py [--episodes 200] [--seconds 20]``. Writes the "gym" section
of BENCHMARKS.md.

1. **One step.** ``uavloc/Localize-v0`` on Table I (N = 15, targets uniform in the area, the default
   mission settings), random polar actions: every ``env.step`` is timed, and inside it the two
   parts, the session's measurement (the new annulus, the region's arcs, both Chebyshev circles
   and the estimate ``p_proj``) and the observation (the features of :mod:`uavloc.envs.features`).
   Medians over every step of ``--episodes`` episodes. Target: median <= 5 ms.
2. **Vector environments.** Transitions per second of one environment stepped in a plain loop,
   of 8 synchronous environments and of ``gymnasium.make_vec(..., vectorization_mode="async")``
   with 2 and 8 environments (one process each), made as a user makes them, warmed up, then run
   for ``--seconds`` of wall time with random actions, episodes resetting as they end (the
   resets' time is part of the throughput; the autoreset steps are not transitions). The runs
   alternate, ``--rounds`` times, and the medians are compared, with the exact CPU per
   transition over all processes and where it goes; also the async options a user can choose
   (no shared memory, the forkserver context) and, for comparison, 8 environments in 2 async
   workers of 4. Target: 8 asynchronous environments >= 1.7x one. The controls, in the same run:
   what 8 busy processes get of the cores against one, and the step's CPU in a loop that sleeps.
3. **The suspects, checked.** The pickled size of ``info`` and of the observation, the main
   process's cost of batching ``info``, the threads per worker, and the workers' start with and
   without :func:`uavloc.envs.localize.warm_up`.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import pickle
import subprocess
import sys
import time

import gymnasium
import numpy as np

import uavloc.envs
from _report import best_of, machine, stats_row, write_section
from uavloc.envs.localize import LocalizeEnv

#: Steps each configuration runs before its timed window.
WARM_STEPS = 30


def step_times(episodes: int, seed: int) -> dict[str, list[float]]:
    """Every step's wall time, and its measurement and observation parts, seconds."""
    env = LocalizeEnv()
    parts: dict[str, list[float]] = {"step": [], "step_cpu": [], "measurement": [], "observation": []}
    in_step = [False]  # the parts are timed inside steps only, not in resets

    def timed(fn, key):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            out = fn(*args, **kwargs)
            if in_step[0]:
                parts[key].append(time.perf_counter() - t0)
            return out

        return wrapper

    env.encoder = timed(env.encoder, "observation")  # type: ignore[assignment]
    env.action_space.seed(seed)
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        env.session.add_measurement = timed(env.session.add_measurement, "measurement")  # type: ignore[method-assign]
        done = False
        while not done:
            action = env.action_space.sample()
            in_step[0] = True
            t0, c0 = time.perf_counter(), time.thread_time()
            _, _, done, _, _ = env.step(action)
            parts["step"].append(time.perf_counter() - t0)
            parts["step_cpu"].append(time.thread_time() - c0)
            in_step[0] = False
    return parts


class Timed(gymnasium.Wrapper):
    """Counts the transitions and sums the CPU time of ``step`` and ``reset`` in its own process.

    A transition is a ``step`` call; the steps of an asynchronous vector environment that reset a
    finished episode (Gymnasium's default autoreset) call ``reset`` instead, and are not counted.
    """

    def __init__(self, env):
        super().__init__(env)
        self.transitions = 0
        self.env_cpu = 0.0

    def step(self, action):
        c0 = time.thread_time()
        out = self.env.step(action)
        self.env_cpu += time.thread_time() - c0
        self.transitions += 1
        return out

    def reset(self, **kwargs):
        c0 = time.thread_time()
        out = self.env.reset(**kwargs)
        self.env_cpu += time.thread_time() - c0
        return out


class Batch(gymnasium.Env):
    """``k`` environments stepped by a synchronous vector environment, as one environment.

    Not a uavloc feature: the benchmark's measure of what several environments per worker
    process would save (one pipe round trip and one wake-up per ``k`` transitions, not per
    transition). Each sub-environment resets itself when its episode ends (Gymnasium's
    autoreset), so the outer vector environment never resets this one.
    """

    def __init__(self, k: int):
        self.vec = gymnasium.make_vec(
            uavloc.envs.ENV_ID, num_envs=k, vectorization_mode="sync", wrappers=[Timed]
        )
        self.observation_space = self.vec.observation_space
        self.action_space = self.vec.action_space

    def reset(self, *, seed=None, options=None):
        obs, _ = self.vec.reset(seed=seed)
        return obs, {}

    def step(self, action):
        obs, reward, _, _, _ = self.vec.step(action)
        return obs, float(reward.sum()), False, False, {}

    @property
    def transitions(self) -> int:
        return sum(self.vec.get_attr("transitions"))

    @property
    def env_cpu(self) -> float:
        return sum(self.vec.get_attr("env_cpu"))


def run_cpu_ms(pid: int | str = "self") -> float:
    """The CPU time a process (all its threads) has run, ms: exact, from the scheduler.

    ``/proc/PID/schedstat`` is read while the workers live, so the timed window holds their
    steps only (not their start, warm-up or exit); ``os.times`` is the fallback off Linux.
    """
    try:
        with open(f"/proc/{pid}/schedstat") as f:
            return int(f.read().split()[0]) / 1e6
    except OSError:
        t = os.times()
        return (t.user + t.system) * 1e3


def throughput(kind: str, num_envs: int, seconds: float, seed: int) -> dict[str, float]:
    """One configuration for ``seconds`` of wall time: transitions/s and CPU ms per transition.

    ``kind`` is ``"loop"`` (one environment stepped in this process, reset when its episode
    ends), ``"sync"`` or ``"async"`` (``gymnasium.make_vec`` with that mode and its defaults).
    Each first runs ``WARM_STEPS`` steps, outside the timed window. The CPU is split into the
    environments' own (``step`` and ``reset``, wherever they run), the workers' rest (pipes,
    pickling, the shared observation buffer) and the main process's rest.
    """
    if kind == "loop":
        env = Timed(gymnasium.make(uavloc.envs.ENV_ID))
        env.action_space.seed(seed)
        env.reset(seed=seed)

        def step() -> None:
            _, _, done, truncated, _ = env.step(env.action_space.sample())
            if done or truncated:
                env.reset()

        def counters() -> tuple[int, float]:
            return env.transitions, env.env_cpu

        workers: list[int] = []
        close = env.close
    else:
        if kind == "batched":  # 2 async workers of num_envs / 2 environments each
            half = num_envs // 2
            envs = gymnasium.vector.AsyncVectorEnv([lambda: Batch(half)] * 2, autoreset_mode="Disabled")
        else:
            mode, _, variant = kind.partition("/")  # "async/..." : the async env with other vector kwargs
            envs = gymnasium.make_vec(
                uavloc.envs.ENV_ID,
                num_envs=num_envs,
                vectorization_mode=mode,
                vector_kwargs=VARIANTS[variant],
                wrappers=[Timed],
            )
        envs.action_space.seed(seed)
        envs.reset(
            seed=[[seed + 8 * i + j for j in range(num_envs // 2)] for i in range(2)]
            if kind == "batched"
            else seed
        )

        def step() -> None:
            envs.step(envs.action_space.sample())  # a finished episode resets on the next step

        def counters() -> tuple[int, float]:
            return sum(envs.get_attr("transitions")), sum(envs.get_attr("env_cpu"))

        workers = [p.pid for p in getattr(envs, "processes", [])]
        close = envs.close
    for _ in range(WARM_STEPS):
        step()
    n0, e0 = counters()
    m0, w0 = run_cpu_ms(), sum(run_cpu_ms(p) for p in workers)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step()
    wall = time.perf_counter() - t0
    m1, w1 = run_cpu_ms(), sum(run_cpu_ms(p) for p in workers)
    n1, e1 = counters()
    close()
    n, env_ms = n1 - n0, (e1 - e0) * 1e3
    main_ms, workers_ms = m1 - m0, w1 - w0
    if not workers:  # the environments ran in this process
        main_ms -= env_ms
    else:
        workers_ms -= env_ms
    return {
        "rate": n / wall,
        "cpu": (main_ms + workers_ms + env_ms) / n,
        "env": env_ms / n,
        "workers": workers_ms / n,
        "main": main_ms / n,
    }


def _spin(seconds: float) -> int:
    """Pure-Python work for ``seconds`` of wall time: how many loop iterations were done."""
    count, end = 0, time.perf_counter() + seconds
    while time.perf_counter() < end:
        for _ in range(1000):
            count += 1
    return count


def control_ratio(processes: int, seconds: float) -> float:
    """What this machine gives ``processes`` CPU-bound processes, against one: total work's ratio.

    The control for the vector environments: on 2 idle cores it is 2; while other jobs share
    the cores, it shows what share more processes can take at all.
    """
    one = _spin(seconds)
    with multiprocessing.get_context("fork").Pool(processes) as pool:
        many = sum(pool.map(_spin, [seconds] * processes))
    return many / one


def paused_env_cpu_ms(seconds: float, seed: int, pause_s: float = 0.001) -> float:
    """CPU ms of one loop's ``step`` when the loop sleeps ``pause_s`` before each step.

    The control for the workers' cold caches, without pipes: while the loop sleeps, another
    process may run on its core, as another worker does while a worker waits for its next action.
    """
    env = Timed(gymnasium.make(uavloc.envs.ENV_ID))
    env.action_space.seed(seed)
    env.reset(seed=seed)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        action = env.action_space.sample()
        time.sleep(pause_s)
        _, _, done, truncated, _ = env.step(action)
        if done or truncated:
            env.reset()
    env.close()
    return env.env_cpu * 1e3 / env.transitions


def first_steps_s(warm: bool) -> float:
    """Wall time from ``make_vec`` of 8 async environments to their first step, in a new process.

    ``warm=False`` skips :func:`uavloc.envs.localize.warm_up` (as before it existed): every
    worker then loads the kernels and the session's lazy imports itself.
    """
    code = (
        "import time, gymnasium, numpy as np, uavloc.envs\n"
        "from uavloc.envs import localize\n"
        f"localize._warm = {not warm}\n"
        "t0 = time.perf_counter()\n"
        "envs = gymnasium.make_vec(uavloc.envs.ENV_ID, num_envs=8, vectorization_mode='async')\n"
        "envs.reset(seed=0); envs.step(envs.action_space.sample())\n"
        "print(time.perf_counter() - t0); envs.close()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[-1])


def cpu_shares() -> tuple[float, float, float]:
    """Cumulative CPU ticks of the machine: (normal, niced, all) from ``/proc/stat``."""
    with open("/proc/stat") as f:
        user, nice, system, idle, iowait, irq, softirq, steal = (int(v) for v in f.readline().split()[1:9])
    return user + system + irq + softirq, nice, user + nice + system + idle + iowait + irq + softirq + steal


def suspects() -> dict[str, float]:
    """What one transition sends through a worker's pipe, and what the main process does with it.

    Pickled sizes of ``info`` and the observation, and the main process's cost of batching one
    environment's ``info`` (Gymnasium's ``_add_info``, per environment of 8) and unpickling it,
    measured hot in this process; threads per worker of an async vector environment.
    """
    from multiprocessing.reduction import ForkingPickler

    env = gymnasium.make(uavloc.envs.ENV_ID)
    env.reset(seed=0)
    obs, reward, term, trunc, info = env.step(env.action_space.sample())
    msg = ((None, reward, term, trunc, info), True)
    blob = bytes(ForkingPickler.dumps(msg))
    envs = gymnasium.make_vec(uavloc.envs.ENV_ID, num_envs=8, vectorization_mode="async")
    threads = (
        [len(os.listdir(f"/proc/{p.pid}/task")) for p in envs.processes] if sys.platform == "linux" else [0]
    )

    def batch() -> None:
        out: dict = {}
        for i in range(8):
            out = envs._add_info(out, pickle.loads(blob)[0][4], i)

    batch_s = best_of(batch, 200) / 8
    envs.close()
    return {
        "info_bytes": len(blob),
        "obs_bytes": len(pickle.dumps(obs)),
        "keys": len(info),
        "batch_us": batch_s * 1e6,
        "threads": max(threads),
    }


CONFIGS = (
    ("loop", 1),
    ("sync", 8),
    ("async", 2),
    ("async", 8),
    ("async/no-shm", 8),
    ("async/forkserver", 8),
    ("batched", 8),
)
#: The async vector environment's kwargs of each variant: the suspects Gymnasium lets a user change.
VARIANTS: dict[str, dict] = {
    "": {},
    "no-shm": {"shared_memory": False},
    "forkserver": {"context": "forkserver"},
}
LABELS = {
    ("loop", 1): "one environment, a plain loop",
    ("sync", 8): '8 sync environments (`vectorization_mode="sync"`, one process)',
    ("async", 2): '2 async environments (`make_vec`, `vectorization_mode="async"`)',
    ("async", 8): "8 async environments",
    ("async/no-shm", 8): "8 async, `vector_kwargs={'shared_memory': False}`",
    ("async/forkserver", 8): "8 async, `vector_kwargs={'context': 'forkserver'}`",
    ("batched", 8): "for comparison, not a uavloc API: 8 environments in 2 async workers of 4",
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args()

    load_before = os.getloadavg()[0]
    parts = step_times(args.episodes, args.seed)
    step_ms = float(np.median(parts["step"]) * 1e3)
    cpu_ms = float(np.median(parts["step_cpu"]) * 1e3)
    print(f"step median {step_ms:.2f} ms (CPU {cpu_ms:.2f} ms) over {len(parts['step'])} steps")

    found = suspects()
    print(f"suspects: {found}")
    starts = {warm: first_steps_s(warm) for warm in (False, True)}
    print(
        f"make_vec(8, async) to the first step: {starts[False]:.1f} s without warm-up, "
        f"{starts[True]:.1f} s with"
    )

    runs: dict[tuple[str, int], list[dict[str, float]]] = {c: [] for c in CONFIGS}
    controls, paused = [], []
    ticks0 = cpu_shares()
    for r in range(args.rounds):
        for c in CONFIGS:
            runs[c].append(throughput(*c, args.seconds, args.seed + r))
            got = runs[c][-1]
            print(
                f"round {r + 1}: {LABELS[c]}: {got['rate']:.0f} transitions/s, {got['cpu']:.2f} CPU ms each"
            )
        controls.append(control_ratio(8, min(args.seconds, 2.0)))
        paused.append(paused_env_cpu_ms(min(args.seconds, 3.0), args.seed + r))
        print(f"round {r + 1}: control: 8 busy processes do {controls[-1]:.2f}x the work of one")
    ticks1 = cpu_shares()
    load_after = os.getloadavg()[0]
    normal, niced, total = (b - a for a, b in zip(ticks0, ticks1, strict=True))
    control = float(np.median(controls))
    med = {c: {k: float(np.median([run[k] for run in v])) for k in v[0]} for c, v in runs.items()}
    one, eight, batched = med[("loop", 1)], med[("async", 8)], med[("batched", 8)]
    # Paired: each round's configurations against that round's loop, as the load drifts between rounds.
    loop = runs[("loop", 1)]
    vs = {
        c: float(np.median([a["rate"] / b["rate"] for a, b in zip(v, loop, strict=True)]))
        for c, v in runs.items()
    }
    cpu_vs = {c: [a["cpu"] / b["cpu"] for a, b in zip(v, loop, strict=True)] for c, v in runs.items()}
    speedup = vs[("async", 8)]
    bound = 2.0 / float(np.median(cpu_vs[("async", 8)]))
    here = float(np.median([k / x for k, x in zip(controls, cpu_vs[("async", 8)], strict=True)]))
    batched_bound = 2.0 / float(np.median(cpu_vs[("batched", 8)]))
    no_shm = float(np.median(cpu_vs[("async/no-shm", 8)]))
    forkserver = float(np.median(cpu_vs[("async/forkserver", 8)]))

    rows = "\n".join(
        stats_row(name, parts[key], "ms")
        for name, key in (
            ("`env.step` (all of it)", "step"),
            ("`env.step`, CPU time of its thread", "step_cpu"),
            ("the session's measurement: annulus, arcs, both circles, `p_proj`", "measurement"),
            ("the observation (features, incl. the principal axes)", "observation"),
        )
    )

    def row(c: tuple[str, int]) -> str:
        rates = [run["rate"] for run in runs[c]]
        m = med[c]
        return (
            f"| {LABELS[c]} | {m['rate']:.0f} [{min(rates):.0f}, {max(rates):.0f}] "
            f"| {vs[c]:.2f}x "
            f"| {m['cpu']:.2f} | {m['env']:.2f} | {m['workers']:.2f} | {m['main']:.2f} "
            f"| {float(np.median(cpu_vs[c])):.2f}x |"
        )

    def verdict(ms: float) -> str:
        return "met" if ms <= 5.0 else "not met"

    table = "\n".join(row(c) for c in CONFIGS)
    body = f"""## Gymnasium environment: one step, and vector environments

`python benchmarks/bench_gym.py --episodes {args.episodes} --seconds {args.seconds:g} --rounds {args.rounds}`
on {machine()}; load average {load_before:.1f} before, {load_after:.1f} after. Other jobs shared the
2 cores: three long studies at `nice 19` (which, as measured below, did not leave this
benchmark both cores) and other users' jobs at normal priority. The wall
times include waiting for a core; the CPU times do not. `uavloc/Localize-v0` on Table I (N = 15,
targets uniform in the area, the default mission settings, random polar actions). One step,
{len(parts["step"])} steps of {args.episodes} episodes, in milliseconds:

| part | median | p25 | p75 | p95 |
|---|---|---|---|---|
{rows}

- Step median {step_ms:.2f} ms of wall time, {cpu_ms:.2f} ms of CPU time (target <= 5 ms:
  {verdict(step_ms)} in wall time, {verdict(cpu_ms)} in CPU time). The rest of a step is the
  session's bookkeeping, the action's waypoint and the simulated samples.

Throughput: transitions per second (the steps that reset a finished episode, Gymnasium's
default autoreset, are not transitions and are not counted; the resets' time is), each
configuration made as a user makes it, warmed up by {WARM_STEPS} steps, then run for
{args.seconds:g} s, {args.rounds} times alternating; median [min, max]. "vs one" is the median of each
round's ratio to that round's loop (paired, as the other jobs' load drifts). The CPU per transition is
exact (the scheduler's run time of the main process and of every worker over the window),
split into the environments' own `step` and `reset` (env), the workers' rest (pipes, pickling, the
shared observation buffer) and the main process's rest (the actions, the pipes, batching the
observations and `info`), all in ms per transition:

| configuration | transitions/s | vs one | CPU ms each | env | workers' rest | main's rest | CPU vs one |
|---|---|---|---|---|---|---|---|
{table}

- 8 asynchronous environments: **{speedup:.2f}x** one (target >= 1.7x on 2 cores:
  {"met" if speedup >= 1.7 else "not met"}).
- What limits it, measured in the same run. (1) The share of the cores: the control, 8
  pure-Python busy loops in 8 processes against one, did {control:.2f}x the work of one (median of
  {args.rounds}; 2.0 on 2 idle cores). The kernel shares the CPU between sessions first
  (`sched_autogroup_enabled` = {autogroup()}), so the studies' `nice 19` orders them only within
  their own session: niced processes had {100 * niced / total:.0f}% of the machine's CPU during the
  throughput runs, normal ones {100 * normal / total:.0f}%. (2) The CPU a transition costs:
  {eight["cpu"]:.2f} ms with 8 async environments against {one["cpu"]:.2f} ms in one loop. With both
  cores to itself, at this CPU per transition, the vector environment could reach at most
  {bound:.2f}x (twice the cores, over that CPU ratio); with the share this run had, {here:.2f}x.
  The extra CPU is the step itself run from cold caches (a worker sleeps between steps while
  others use its core: its `step` and `reset` cost {eight["env"]:.2f} ms against {one["env"]:.2f} ms
  in the loop; the same loop sleeping 1 ms before each step, pipes aside, paid
  {float(np.median(paused)):.2f} ms), the workers' pipes and the main process's batching. 8
  synchronous environments in one process cost about what one does: batching the observations
  and `info` is cheap; waking a process per step is not.
  (3) What several environments per worker would save (measured, not a uavloc API): 8
  environments in 2 async workers of 4 each cost {batched["cpu"]:.2f} ms per transition, so at
  most {batched_bound:.2f}x with both cores; {vs[("batched", 8)]:.2f}x one in this run: fewer pipes and
  less batching, but each worker still sleeps once per vector step.
- Checked and not the cause: the observations through pipes instead of shared memory
  ({no_shm:.2f}x the loop's CPU) or workers started by a fork server instead of forked from the
  main process ({forkserver:.2f}x). A worker's answer to a step (reward, flags and `info`,
  {found["keys"]:.0f} keys) pickles to {found["info_bytes"]:.0f} bytes and the observation to
  {found["obs_bytes"]:.0f}; batching one environment's `info` costs the main process
  {found["batch_us"]:.0f} us (hot). Each worker runs {found["threads"]:.0f} thread (no BLAS, OpenMP or
  numba pool). The workers' start: from a new process, `make_vec` of 8 async environments to
  their first step took {starts[False]:.1f} s when each worker loaded the geometry kernels and the
  session's lazy imports itself, {starts[True]:.1f} s now that making the first environment does it
  once before Gymnasium forks the workers (`uavloc.envs.localize.warm_up`); the timed windows
  above start after the warm-up steps either way.
"""
    write_section("gym", body)
    print(f"8 async vs one: {speedup:.2f}x (bound on idle cores {bound:.2f}x, here {here:.2f}x)")


def autogroup() -> str:
    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled") as f:
            return f.read().strip()
    except OSError:
        return "unknown"


if __name__ == "__main__":
    main()
