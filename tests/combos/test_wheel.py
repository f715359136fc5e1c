"""The wheel ships conf/, the robot description and the plugins; installed outside the checkout it plans."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_wheel_installs_into_clean_venv_and_plans(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                    "-w", str(dist), str(ROOT)], check=True, cwd=tmp_path)
    wheel = next(dist.glob("clamber-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for required in ("clamber/conf/config.yaml", "clamber/conf/robot/talos.yaml", "clamber/py.typed",
                     "clamber/builtin/distance/dijkstra.py", "clamber/builtin/quasistatic/checker.py",
                     "clamber_kinematics/__init__.py", "clamber_dynamics/models/talos/category_1.pt"):
        assert required in names, required
    assert not any(n.startswith(("core/", "plugins/")) for n in names)

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.check_output([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                        text=True).strip())
    # dependencies come from the development environment; clamber itself only from the wheel
    (site / "clamber_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
                    str(wheel)], check=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "ROS_PACKAGE_PATH")}
    env["CLAMBER_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # the dev environment's editable plugins are not on this path
    located = subprocess.check_output([str(python), "-c", "import clamber; print(clamber.__file__)"],
                                      text=True, cwd=work, env=env).strip()
    assert located.startswith(str(venv)), located
    clamber = venv / "bin" / "clamber"
    plan = subprocess.run([str(clamber), "plan", "env=flat", "time_limit=20", "out=plan.json", "plot=plan.png",
                           "search.stop_at_first=true", "progress=false"], cwd=work, env=env,
                          capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    assert json.loads((work / "plan.json").read_text())["status"] == "success"
    assert (work / "plan.png").stat().st_size > 0
    checked = subprocess.run([str(clamber), "validate", "plan.json"], cwd=work, env=env,
                             capture_output=True, text=True)
    assert checked.returncode == 0, checked.stdout + checked.stderr
