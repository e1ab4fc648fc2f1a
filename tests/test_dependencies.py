"""Optional dependencies: what a core install (without the extras) can and cannot do."""

import subprocess
import sys

from activetouch.cli import main


def test_scheduler_without_dask_names_the_extra_to_install(tmp_path, monkeypatch, capsys):
    for name in ("dask", "dask.distributed", "distributed"):
        monkeypatch.setitem(sys.modules, name, None)  # import fails as if not installed
    args = ["learn", "curvature", "--optimiser", "xnes", "--trials", "1", "--no-progress"]
    status = main([*args, "--scheduler", "tcp://127.0.0.1:1", "--out", str(tmp_path / "run")])
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "activetouch learn: error: --scheduler needs Dask, which is not installed: "
        "pip install 'activetouch[cluster]'"
    ]


def test_the_core_library_imports_without_dask():
    code = (
        "import sys; sys.modules['dask'] = sys.modules['distributed'] = None\n"
        "import activetouch, activetouch.cli, activetouch.search, activetouch.experiments\n"
        "import activetouch.hardware, activetouch.tasks, activetouch.estimators\n"
        "assert 'dask.distributed' not in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
