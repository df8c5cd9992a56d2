from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline.exec import make_executor

REPO = Path(__file__).resolve().parents[2]


def _square_array(n: int) -> np.ndarray:
    if n < 0:
        raise ValueError(f"negative size {n}")
    return np.full((n, 3), n, dtype=np.float32)


@pytest.mark.parametrize("kind", ["serial", "process"])
def test_results_in_order_with_errors_kept(kind):
    ex = make_executor(kind, workers=2, progress=False)
    outcomes = list(ex.map(_square_array, [3, -1, 5, 0], desc="test"))
    assert [o.item for o in outcomes] == [3, -1, 5, 0]
    assert [o.ok for o in outcomes] == [True, False, True, True]
    assert outcomes[0].value.shape == (3, 3) and outcomes[2].value[0, 0] == 5
    assert "negative size -1" in str(outcomes[1].error) and "ValueError" in outcomes[1].traceback


def test_unknown_kind_says_what_is_allowed():
    with pytest.raises(ValueError, match="serial, process, ray"):
        make_executor("threads")


def test_process_pool_runs_in_other_processes():
    ex = make_executor("process", workers=2, progress=False)
    values = [o.value for o in ex.map(math.factorial, [10, 12, 14])]
    assert values == [math.factorial(10), math.factorial(12), math.factorial(14)]


POOL_SCRIPT = """
import os, sys, time
from pipeline.exec import make_executor

def task(marker):
    with open(marker, "w") as f:
        f.write(str(os.getpid()))
    time.sleep(120)

if __name__ == "__main__":
    folder = sys.argv[1]
    ex = make_executor("process", workers=2, progress=False)
    list(ex.map(task, [os.path.join(folder, f"running-{i}") for i in range(4)]))
"""


def _alive(pid: int) -> bool:
    psutil = pytest.importorskip("psutil")  # a dependency of dvc
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_no_worker_survives_kill_9_of_its_parent(tmp_path):
    """Guards: `kill -9` of a stage left its two spawn-pool workers running (orphans of
    about 750 MB each, until their task ended). Now every worker is gone within 10 s."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    script = tmp_path / "pool.py"
    script.write_text(POOL_SCRIPT)
    env = {**os.environ, "PYTHONPATH": str(repo)}
    parent = subprocess.Popen([sys.executable, str(script), str(tmp_path)], cwd=repo, env=env)
    try:
        deadline = time.monotonic() + 120
        while len(list(tmp_path.glob("running-*"))) < 2:  # both workers are inside a task
            assert parent.poll() is None, "the pool script ended early"
            assert time.monotonic() < deadline, "the workers never started their tasks"
            time.sleep(0.2)
        workers = {int(p.read_text()) for p in tmp_path.glob("running-*")}
        assert len(workers) == 2 and parent.pid not in workers
        assert all(_alive(pid) for pid in workers)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        survivors = [pid for pid in workers if _alive(pid)]
    finally:
        if parent.poll() is None:
            parent.kill()
    for pid in survivors:  # clean up before failing, so a failure leaves nothing running
        os.kill(pid, signal.SIGKILL)
    assert not survivors, f"workers {survivors} outlived their killed parent by 10 s"


def test_ray_without_ray_names_the_package_and_the_extra():
    """Guards: executor.kind ray without ray installed ended in a traceback."""
    import importlib.util

    from pipeline.exec import ExecutorUnavailable

    if importlib.util.find_spec("ray") is not None:
        pytest.skip("ray is installed here")
    with pytest.raises(ExecutorUnavailable) as err:
        make_executor("ray", workers=2, progress=False)
    assert "'ray' is not installed" in str(err.value) and "pip install -e '.[ray]'" in str(err.value)


OPENMP_SCRIPT = """
import sys, torch
from pipeline.exec.executors import ProcessExecutor
torch.set_num_threads(2)
a = torch.rand(3000, 3); torch.cdist(a, a)  # the stage process's OpenMP pool, before the fork
def work(n):
    x = torch.rand(n, 3)
    return float(torch.cdist(x, x).sum())
outcomes = list(ProcessExecutor(2, progress=False, method=sys.argv[1]).map(work, [2000, 2100, 2200]))
print("ok" if all(o.ok for o in outcomes) else [o.error for o in outcomes])
"""


def test_forked_workers_use_torch_after_the_stage_process_has(tmp_path):
    """ingest@intercap hung: the stage process ran a parallel torch op, then its forked
    workers entered OpenMP regions whose thread pool had not survived the fork (libgomp
    deadlock). Forked workers now run torch on one thread."""
    res = subprocess.run([sys.executable, "-c", OPENMP_SCRIPT, "auto"], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path, env={**os.environ, "PYTHONPATH": str(REPO)})
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr[-2000:]


def test_ray_starts_a_local_cluster_or_joins_one():
    from pipeline.exec.executors import ray_init_args

    assert ray_init_args(None, 2)["num_cpus"] == 2 and "address" not in ray_init_args(None, 2)
    assert ray_init_args("local", 3)["num_cpus"] == 3
    for address in ("auto", "10.0.0.5:6379", "ray://head:10001"):
        args = ray_init_args(address, 2)
        assert args["address"] == address and "num_cpus" not in args  # a joined cluster has its own CPUs


def test_ray_tasks_ask_for_a_gpu_only_where_the_cluster_has_one():
    from pipeline.exec.executors import ray_task_options

    assert ray_task_options(1.0, 8.0) == {"num_cpus": 1, "num_gpus": 1.0}
    assert ray_task_options(0.0, 8.0) == {"num_cpus": 1}
    assert ray_task_options(1.0, 0.0) == {"num_cpus": 1}  # would never be scheduled: run on the CPU
    assert ray_task_options(0.5, 8.0)["num_gpus"] == 0.5
    assert ray_task_options(0.0, 0.0, cpus_per_task=4) == {"num_cpus": 4}  # correct.threads: 4


def test_ray_auto_without_a_cluster_says_what_to_do():
    pytest.importorskip("ray")
    import ray

    from pipeline.exec import ExecutorUnavailable

    if ray.is_initialized() or Path("/tmp/ray/ray_current_cluster").exists() or os.environ.get("RAY_ADDRESS"):
        pytest.skip("a Ray cluster is running here: auto would join it")
    with pytest.raises(ExecutorUnavailable) as err:
        make_executor("ray", address="auto", progress=False)
    assert "executor.address='auto'" in str(err.value) and "ray start --head" in str(err.value)
