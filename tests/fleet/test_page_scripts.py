"""Every page script parses as an ES module: one slip (a name declared twice) would
leave a whole page blank, and only a browser test would notice, slowly."""

import shutil
import subprocess
from pathlib import Path

import pytest

SCRIPTS = sorted((Path(__file__).resolve().parents[2] / "static" / "js").glob("*.js"))


@pytest.mark.skipif(shutil.which("node") is None, reason="needs Node.js to parse the scripts")
@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_the_page_script_parses(script):
    checked = subprocess.run(
        ["node", "--input-type=module", "--check"],
        input=script.read_bytes(),
        capture_output=True,
        timeout=60,
    )
    assert checked.returncode == 0, checked.stderr.decode()
