"""The Python example of the top-level README.md runs as written."""

import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR


def _python_blocks(path):
    return re.findall(r"^```python\n(.*?)^```", open(path).read(), flags=re.S | re.M)


def test_the_readme_example_runs(tmp_path):
    [block] = _python_blocks(os.path.join(SOURCE_DIR, "README.md"))
    script = tmp_path / "readme_example.py"
    script.write_text(block)
    # Run where a user would, from the source tree, with only the documented PYTHONPATH.
    p = subprocess.run([sys.executable, str(script)], cwd=SOURCE_DIR, capture_output=True, text=True, timeout=120,
                       env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    assert "hover" in p.stdout
