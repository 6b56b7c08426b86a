"""keep_freed_memory: a training-like loop of large tensors stops page-faulting its memory in anew."""
import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Four tensors of 4-24 MB (12288 pages) allocated and freed per step, as a training step does with its
# activations; prints the minor page faults per step after three warm-up steps.
_LOOP = """
import resource, sys, torch
from lidar3d.utils.malloc import keep_freed_memory
if sys.argv[1] == "tuned" and not keep_freed_memory():
    sys.exit(print("not glibc"))
def step():
    return sum(float(torch.ones(n)[-1]) for n in (1 << 20, 2 << 20, 6 << 20, 3 << 20))
for _ in range(3):
    step()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    step()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20)
"""


def _faults_per_step(mode):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=REPO)
    for k in [k for k in env if k.startswith("MALLOC_") or k == "GLIBC_TUNABLES"]:
        del env[k]
    out = subprocess.run([sys.executable, "-c", _LOOP, mode], env=env, capture_output=True, text=True, check=True)
    last = out.stdout.strip().splitlines()[-1]
    if last == "not glibc":
        pytest.skip("the C library is not glibc: keep_freed_memory changes nothing here")
    return float(last)


def test_freed_blocks_are_reused_instead_of_faulted_in_again():
    tuned, default = _faults_per_step("tuned"), _faults_per_step("default")
    assert tuned < 64, f"{tuned} page faults per step with freed memory kept (a step touches 12288 pages)"
    assert tuned <= default
