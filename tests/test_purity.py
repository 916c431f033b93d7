"""drystone.sim and the rules layer drystone.game are pure: importing them pulls in no learning, environment
or plotting library."""

import subprocess
import sys

FORBIDDEN = ("torch", "gymnasium", "pettingzoo", "matplotlib", "torch_geometric", "ray")


def test_sim_imports_no_heavy_libraries():
    code = (
        "import sys, drystone.sim, drystone.game, drystone.cli\n"
        f"bad = [m for m in {FORBIDDEN!r} if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"drystone.sim imported {out.stdout.strip()}"


def test_importing_prints_nothing():
    code = "import drystone.sim as s; st = s.Structure.empty(5, 5).add_ground([(1, 0, 1)]); st.is_stable()"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout == "" and out.stderr == ""


def test_the_command_line_starts_without_torch():
    code = (
        "import sys, drystone.cli\n"
        "drystone.cli.build_parser()\n"
        "print(','.join(m for m in ('torch', 'torch_geometric') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"building the parser imported {out.stdout.strip()}"
