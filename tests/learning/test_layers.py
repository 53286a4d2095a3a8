import subprocess
import sys


def test_ds_and_learning_import_neither_pybullet_nor_hydra():
    code = ("import sys, emds_lab.ds, emds_lab.learning, emds_lab.bench.learning; "
            "bad = [m for m in ('pybullet', 'hydra') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
