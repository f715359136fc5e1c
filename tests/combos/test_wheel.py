"""The core's wheel is the core alone; each plugin's wheel holds its own package, data and entry point.

Installed outside the checkout, the core's wheel plans. ``.ci/split-install``
goes further (fresh venvs, each distribution alone, its own dependencies).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
IGNORE = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", "dist")
HEAVY = ("torch", "placo", "pin", "example-robot-data", "meshcat")


def _build(tmp_path: Path) -> dict[str, Path]:
    """The four wheels, from clean copies (a stale ``build/`` folder must not leak into a wheel)."""
    src = tmp_path / "src"
    (src / "core").mkdir(parents=True)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / "core" / name)
    shutil.copytree(ROOT / "core", src / "core" / "core", ignore=IGNORE)
    for name in ("clamber_kinematics", "clamber_dynamics", "clamber_library"):
        shutil.copytree(ROOT / "plugins" / name, src / name, ignore=IGNORE)
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist),
                    str(src / "core"), str(src / "clamber_kinematics"), str(src / "clamber_dynamics"),
                    str(src / "clamber_library")],
                   check=True, cwd=tmp_path, capture_output=True)
    return {name: next(dist.glob(f"{name}-*.whl"))
            for name in ("clamber", "clamber_kinematics", "clamber_dynamics", "clamber_library")}


def _metadata(wheel: Path) -> tuple[set[str], str, str]:
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        info = next(n.split("/")[0] for n in names if ".dist-info/" in n)
        return names, archive.read(f"{info}/METADATA").decode(), archive.read(f"{info}/entry_points.txt").decode()


def test_wheels_split_and_core_wheel_plans_in_clean_venv(tmp_path: Path) -> None:
    wheels = _build(tmp_path)
    names, metadata, entry_points = _metadata(wheels["clamber"])
    for required in ("clamber/conf/config.yaml", "clamber/conf/robot/talos.yaml", "clamber/py.typed",
                     "clamber/builtin/distance/dijkstra.py", "clamber/builtin/quasistatic/checker.py"):
        assert required in names, required
    assert {n.split("/")[0] for n in names if ".dist-info" not in n} == {"clamber"}
    requires = [line.split()[1] for line in metadata.splitlines() if line.startswith("Requires-Dist:")
                and "extra ==" not in line]
    assert not [r for r in requires if r.split("=")[0].split(">")[0].split("<")[0] in HEAVY], requires
    assert "clamber.builtin = clamber.builtin" in entry_points
    for plugin, data in (("clamber_kinematics", "clamber_kinematics/checker.py"),
                         ("clamber_dynamics", "clamber_dynamics/models/talos/category_1.pt")):
        names, metadata, entry_points = _metadata(wheels[plugin])
        assert {n.split("/")[0] for n in names if ".dist-info" not in n} == {plugin}
        assert data in names and f"{plugin} = {plugin}" in entry_points
        assert "Requires-Dist: clamber" in metadata
    assert "clamber_dynamics/conf/experiment/ch6_dynamic.yaml" in names
    assert "Requires-Dist: torch==2.13.0" in metadata
    names, metadata, entry_points = _metadata(wheels["clamber_library"])   # the shipped Talos plan library
    assert {n.split("/")[0] for n in names if ".dist-info" not in n} == {"clamber_library"}
    for required in ("clamber_library/libraries/talos/library.sqlite", "clamber_library/libraries/talos/manifest.json",
                     "clamber_library/conf/experiment/ch4_library.yaml"):
        assert required in names, required
    assert "clamber_library = clamber_library" in entry_points and "Requires-Dist: clamber" in metadata

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = Path(subprocess.check_output([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                        text=True).strip())
    # dependencies come from the development environment; clamber itself only from the wheel
    (site / "clamber_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
                    str(wheels["clamber"])], check=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "ROS_PACKAGE_PATH")}
    env["CLAMBER_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # the dev environment's editable plugins are not on this path
    located = subprocess.check_output([str(python), "-c", "import clamber; print(clamber.__file__)"],
                                      text=True, cwd=work, env=env).strip()
    assert located.startswith(str(venv)), located
    clamber = venv / "bin" / "clamber"
    listed = subprocess.run([str(clamber), "plugins"], cwd=work, env=env, capture_output=True, text=True)
    assert listed.stdout.splitlines()[0] == "clamber.builtin 0.1.0", listed.stdout + listed.stderr
    plan = subprocess.run([str(clamber), "plan", "env=flat", "time_limit=20", "out=plan.json", "plot=plan.png",
                           "search.stop_at_first=true", "progress=false"], cwd=work, env=env,
                          capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    assert json.loads((work / "plan.json").read_text())["status"] == "success"
    assert (work / "plan.png").stat().st_size > 0
    checked = subprocess.run([str(clamber), "validate", "plan.json"], cwd=work, env=env,
                             capture_output=True, text=True)
    assert checked.returncode == 0, checked.stdout + checked.stderr
