"""The console script: a Ctrl-C while the command line is still importing is 'interrupted'."""
import subprocess
import sys

CHILD = """
import sys
class CtrlC:
    def find_spec(self, name, path=None, target=None):
        if name == 'flexfmu.cli':
            raise KeyboardInterrupt        # as if Ctrl-C arrived while importing the CLI
sys.meta_path.insert(0, CtrlC())
from flexfmu._console import main
sys.exit(main())
"""


def test_ctrl_c_while_importing_is_interrupted():
    p = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=60)
    assert p.returncode == 130
    assert p.stderr.strip() == "flexfmu: interrupted"


def test_python_dash_m_flexfmu_runs_the_cli():
    p = subprocess.run([sys.executable, "-m", "flexfmu", "--version"], capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 0 and p.stdout.startswith("flexfmu ")
