import subprocess
import sys

import clothfold


def test_every_exported_name_resolves():
    for name in clothfold.__all__:
        assert hasattr(clothfold, name), name


def test_import_does_not_import_mujoco():
    code = "import sys, clothfold; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_no_mujoco_import_outside_sim():
    from pathlib import Path

    root = Path(clothfold.__file__).parent
    offenders = []
    for path in root.rglob("*.py"):
        if "sim" in path.relative_to(root).parts[:1]:
            continue
        for line in path.read_text().splitlines():
            s = line.strip()
            if s.startswith(("import mujoco", "from mujoco")):
                offenders.append(str(path))
    assert offenders == []
