"""Run one symfall command on a nearly full disk (test helper, not a test module).

``unshare --mount --propagation private python _fulldisk.py SPEC.json`` mounts a small tmpfs at
``SPEC["dir"]`` (private to this mount namespace: it vanishes with the process), puts the files
``SPEC["files"]`` (name → text) there, fills the rest so that ``SPEC["free"]`` bytes are left,
runs ``python -m symfall SPEC["argv"]`` (``{dir}`` in an argument is the mount) with the
environment additions ``SPEC["env"]``, and prints one JSON object: the exit status, stderr, and
whether every file put there is byte-identical afterwards, and the names left on the disk.
With ``SPEC["then"]`` (another argv) the filler is removed and that command runs next
(``then``: its status and stderr).
Only root (CAP_SYS_ADMIN) can do this; the tests skip otherwise.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path


def _fill(disk: Path, free: int) -> None:
    st = os.statvfs(disk)
    room = st.f_bavail * st.f_frsize - free
    if room > 0:
        with open(disk / "filler", "wb") as fh:
            fh.write(b"\0" * room)


def main() -> None:
    spec = json.loads(Path(sys.argv[1]).read_text())
    disk = Path(spec["dir"])
    disk.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={spec['size']}", "tmpfs", str(disk)],
                   check=True)
    for name, text in spec.get("files", {}).items():
        (disk / name).parent.mkdir(parents=True, exist_ok=True)
        (disk / name).write_text(text)
    _fill(disk, int(spec["free"]))
    before = {name: (disk / name).read_bytes() for name in spec.get("files", {})}
    argv = [a.replace("{dir}", str(disk)) for a in spec["argv"]]
    env = dict(os.environ, **{k: v.replace("{dir}", str(disk)) for k, v in
                              spec.get("env", {}).items()})
    proc = subprocess.run([sys.executable, "-m", "symfall", *argv], capture_output=True,
                          text=True, env=env, cwd=spec.get("cwd"), timeout=600)
    same = all((disk / n).read_bytes() == b for n, b in before.items())
    out = {"returncode": proc.returncode, "stderr": proc.stderr, "stdout": proc.stdout,
           "unchanged": same, "names": sorted(os.listdir(disk))}
    if spec.get("then"):
        (disk / "filler").unlink(missing_ok=True)
        then = subprocess.run([sys.executable, "-m", "symfall",
                               *[a.replace("{dir}", str(disk)) for a in spec["then"]]],
                              capture_output=True, text=True, env=env, timeout=600)
        out["then"] = {"returncode": then.returncode, "stderr": then.stderr,
                       "stdout": then.stdout}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
