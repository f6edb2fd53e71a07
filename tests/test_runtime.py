"""tcoaster.runtime: pinning Taichi's CPU worker threads."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SNIPPET = """
import json, os
from tcoaster import runtime
runtime.init("cpu")
from taichi.lang import impl
me = os.getpid()
aff = {t: sorted(os.sched_getaffinity(int(t))) for t in sorted(os.listdir(f"/proc/{me}/task"), key=int)}
print(json.dumps({"workers": int(impl.current_cfg().cpu_max_num_threads),
                  "allowed": sorted(os.sched_getaffinity(0)), "threads": aff}))
"""


def run_init(env_pin: str | None) -> dict:
    env = dict(os.environ)
    env.pop("TCOASTER_PIN_THREADS", None)
    if env_pin is not None:
        env["TCOASTER_PIN_THREADS"] = env_pin
    out = subprocess.run([sys.executable, "-c", SNIPPET], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


needs_cpus = pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2
    or not os.path.isdir("/proc/self/task"),
    reason="thread pinning needs Linux and at least two CPUs")


@needs_cpus
def test_workers_are_pinned_one_per_cpu():
    info = run_init(None)
    pinned = [cpus for cpus in info["threads"].values() if len(cpus) == 1]
    n = min(info["workers"], len(info["allowed"]))
    # the last threads ti.init started are the workers: one per allowed CPU, round robin
    assert len(pinned) == info["workers"]
    assert len({c[0] for c in pinned}) == n
    assert all(c[0] in info["allowed"] for c in pinned)
    # the main thread keeps every CPU
    main = list(info["threads"].values())[0]
    assert main == info["allowed"]


@needs_cpus
def test_pinning_can_be_switched_off():
    info = run_init("0")
    assert all(cpus == info["allowed"] for cpus in info["threads"].values())


def test_kernel_compile_errors_still_name_the_file_line_and_source(tmp_path):
    """The short source positions (runtime._short_source_positions) keep what a compile
    error needs: the file, the line and the offending source line."""
    import importlib.util

    import numpy as np

    from tcoaster import runtime

    runtime.ensure_init()
    from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext

    assert getattr(ASTTransformerContext.get_pos_info, "_tcoaster", False)
    source = tmp_path / "broken_kernel.py"
    source.write_text("import taichi as ti\n\n\n@ti.kernel\n"
                      "def broken(a: ti.types.ndarray(dtype=ti.f64, ndim=1)):\n"
                      "    for i in range(a.shape[0]):\n"
                      "        a[i] = no_such_name_here * 2.0\n")
    spec = importlib.util.spec_from_file_location("broken_kernel", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(Exception) as err:
        module.broken(np.zeros(3))
    text = str(err.value)
    assert str(source) in text and "line 7" in text, text
    assert "a[i] = no_such_name_here * 2.0" in text and "no_such_name_here" in text


def test_full_source_positions_on_request():
    snippet = ("import os; from tcoaster import runtime; runtime.init('cpu');"
               "from taichi.lang.ast.ast_transformer_utils import ASTTransformerContext as C;"
               "print(getattr(C.get_pos_info, '_tcoaster', False))")
    env = dict(os.environ, TCOASTER_TAICHI_POS_INFO="full")
    out = subprocess.run([sys.executable, "-c", snippet], env=env, capture_output=True,
                         text=True, check=True, timeout=300)
    assert out.stdout.strip().splitlines()[-1] == "False"
