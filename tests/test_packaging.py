"""A wheel built from the checkout carries the shipped data, and the installed package finds it."""

import json
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_DATA = "acganirl/data"
MANIFEST = f"{PACKAGE_DATA}/demos/manifest.json"
SCENE_FILE = f"{PACKAGE_DATA}/forecast/highway-env.npz"

# Run with only the unpacked wheel and the venv's site-packages on sys.path. ``-I -S`` skips PYTHONPATH, the
# working directory and every .pth file, so the editable install's path entry (or finder) cannot shadow the wheel.
PROBE = """
import json, sys
from pathlib import Path
wheel_root, site_dirs = sys.argv[1], json.loads(sys.argv[2])
sys.path[:] = [wheel_root, *sys.path, *site_dirs]
import acganirl, acganirl.experts
from acganirl import shipped_data
train, heldout, entry = shipped_data.shipped("InvertedPendulum-v5")
demos_file = shipped_data.DEFAULT_DATA_DIR / "demos" / entry["demos"]
print(json.dumps({
    "modules": [acganirl.__file__, acganirl.experts.__file__, shipped_data.__file__],
    "data_dir": str(shipped_data.DEFAULT_DATA_DIR),
    "scene_file": str(shipped_data.DEFAULT_SCENE_FILE),
    "scene_file_exists": shipped_data.DEFAULT_SCENE_FILE.is_file(),
    "n_train": train.n_episodes,
    "n_heldout": heldout.n_episodes,
    "demos_sha256_ok": shipped_data.sha256(demos_file) == entry["demos_sha256"],
    "sys_path": sys.path,
}))
"""


def source_copy(dest: Path) -> Path:
    """The files a build reads, copied so that the in-tree build leaves no build/ or egg-info in the checkout."""
    dest.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE", "MANIFEST.in", "setup.py", "setup.cfg"):
        if (REPO / name).exists():
            shutil.copy2(REPO / name, dest / name)
    shutil.copytree(REPO / "src", dest / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    return dest


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("wheel-build")
    src = source_copy(tmp / "src-copy")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
                           "-w", str(tmp / "dist"), "."], cwd=src, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    (path,) = (tmp / "dist").glob("acganirl-*.whl")
    return path


def test_wheel_holds_every_shipped_file(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        assert MANIFEST in names, f"{wheel.name} holds no {MANIFEST}"
        manifest = json.loads(zf.read(MANIFEST))
    assert manifest["sets"], "the manifest in the wheel names no sets"
    expected = {SCENE_FILE}
    for entry in manifest["sets"].values():
        expected |= {f"{PACKAGE_DATA}/demos/{entry['demos']}", f"{PACKAGE_DATA}/experts/{entry['expert']}"}
    assert not expected - names, f"missing from the wheel: {sorted(expected - names)}"
    assert not any(name.endswith(".lock") for name in names)


def test_installed_wheel_finds_its_own_shipped_data(wheel, tmp_path):
    root = tmp_path / "unpacked"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(root)
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    site_dirs = list(dict.fromkeys(sysconfig.get_paths()[key] for key in ("purelib", "platlib")))
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", PROBE, str(root), json.dumps(site_dirs)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not any(Path(p).resolve().is_relative_to(REPO / "src") for p in found["sys_path"]), found["sys_path"]
    for module in found["modules"]:
        assert Path(module).is_relative_to(root), f"{module} was not imported from the unpacked wheel"
    assert Path(found["data_dir"]) == root / PACKAGE_DATA
    assert Path(found["scene_file"]) == root / SCENE_FILE and found["scene_file_exists"]
    assert (found["n_train"], found["n_heldout"]) == (32, 8)
    assert found["demos_sha256_ok"]
