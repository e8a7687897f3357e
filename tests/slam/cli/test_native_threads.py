from __future__ import annotations

import os
import subprocess
import sys

import pytest

# What VARIABLE holds at the moment numpy starts loading under `import slam.cli` (Open3D loads
# later still, at the loop search).
PROBE = """
import os, sys
seen = []
class Watch:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and not seen:
            seen.append(os.environ.get("VARIABLE", "unset"))
        return None
sys.meta_path.insert(0, Watch())
import slam.cli
print(seen[0] if seen else "numpy not loaded")
"""


def _setting_when_numpy_loads(variable: str, env: dict[str, str]) -> str:
    probe = PROBE.replace("VARIABLE", variable)
    done = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    )
    return done.stdout.strip()


@pytest.mark.parametrize("variable", ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"])
def test_native_libraries_load_with_one_thread_unless_the_user_chose(variable: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != variable}
    assert _setting_when_numpy_loads(variable, env) == "1"
    assert _setting_when_numpy_loads(variable, {**env, variable: "2"}) == "2"
