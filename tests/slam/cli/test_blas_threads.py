from __future__ import annotations

import os
import subprocess
import sys

# What OPENBLAS_NUM_THREADS holds at the moment numpy starts loading under `import slam.cli`.
PROBE = """
import os, sys
seen = []
class Watch:
    def find_spec(self, name, path=None, target=None):
        if name == "numpy" and not seen:
            seen.append(os.environ.get("OPENBLAS_NUM_THREADS", "unset"))
        return None
sys.meta_path.insert(0, Watch())
import slam.cli
print(seen[0] if seen else "numpy not loaded")
"""


def _setting_when_numpy_loads(env: dict[str, str]) -> str:
    done = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    return done.stdout.strip()


def test_numpy_loads_with_one_blas_thread_unless_the_user_chose() -> None:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    assert _setting_when_numpy_loads(env) == "1"
    assert _setting_when_numpy_loads({**env, "OPENBLAS_NUM_THREADS": "2"}) == "2"
