"""Issue 17, item 5: every humanoid of ../shared/robot-urdf*/ imports into a robot that
stands through walk initiation with the Geyer-Herr 2010 reflex parameters (`--params gh10`)
and then steps: the scaled standing pose, contact and actuator defaults of its size.

"Steps" is a touch-down of a swing foot after initiation (the gait state machine's swing ->
stance).  gh10 is not tuned for any of these robots and every one of them falls a few
seconds in; the test asks for what an untuned reflex walker must show first: it stands the
initiation out and lifts and puts down a foot.

One module fixture imports all of them into a temporary folder; each robot then gets one
recorded rollout of DURATION s (initiation plus STEPPING s), so the suite pays one compile
per robot.  Cassie is excluded (below, with the reason).  Every imported model is also
checked to be drawn joined up (item 7).
"""

import pathlib

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

import visual_check
from conftest import per_robot
from jaxwalk import cli

SHARED = pathlib.Path(__file__).resolve().parents[1].parent / "shared"
EXTRA = sorted(SHARED.glob("robot-urdf*/*/*.urdf"))
STEPPING = 1.5          # s of walking after initiation
MIN_STRIKES = 1         # touch-downs after initiation, both feet together
# `make test` stands the lightest and the heaviest (3.1 and 132 kg; every one imports and is
# drawn joined in both); JAXWALK_SLOW_TESTS=1 stands every one.
STAND_DEFAULT = ("robotis_op3", "jaxon")
# Robots the walking model cannot stand, and why.
EXCLUDED = {
    "bolt": "point feet: its legs have hip and knee pitch only, no ankle (import refuses it)",
    "cassie": "closed chains cut to a tree: without the Achilles and plantar rods the file's "
              "five pitch joints per leg are independent; the reader keeps hip, tarsus and foot "
              "pitch and locks knee and shin, and that leg falls at 1.4 s, within initiation",
}

pytestmark = pytest.mark.skipif(not EXTRA, reason=f"no URDFs under {SHARED}/robot-urdf*")


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
  """robot -> (exit code, folder) of `jaxwalk import-urdf` on each file."""
  root = tmp_path_factory.mktemp("imported")
  out = {}
  for path in EXTRA:
    name = path.parent.name
    result = CliRunner().invoke(cli.app, ["import-urdf", str(path), "--name", name,
                                          "--out", str(root / name)])
    out[name] = (result.exit_code, root / name, result.output)
  return out


@pytest.mark.parametrize("robot", [p.parent.name for p in EXTRA])
def test_imports_and_is_drawn_joined(imported, robot):
  code, folder, output = imported[robot]
  if robot == "bolt":
    assert code == 2 and "no ankle" in output, output
    return
  assert code == 0, output
  readme = (folder / "README.md").read_text()
  for section in ("## Segments", "## Joints kept", "## Joints locked", "## Feet", "## Warnings"):
    assert section in readme
  model = mujoco.MjModel.from_xml_path(str(folder / f"{robot}.xml"))
  assert visual_check.disjoint(model) == []


@pytest.mark.parametrize("robot", per_robot([p.parent.name for p in EXTRA if p.parent.name not in EXCLUDED],
                                            STAND_DEFAULT))
def test_stands_through_initiation_and_steps(imported, robot):
  from jaxwalk.assembly.params import load_params_file
  from jaxwalk.sim.robot import load_robot
  from jaxwalk.sim.rollout import rollout
  code, folder, output = imported[robot]
  assert code == 0, output
  r = load_robot(folder)
  duration = r.init.duration + STEPPING
  out = rollout(r, load_params_file("gh10", r.space), duration=duration, record=True)
  assert out["time_walked"] > r.init.duration, out      # stood through initiation
  traj = out["trajectory"]
  stance, time = np.asarray(traj["stance"], bool), np.asarray(traj["time"])
  after = time[1:] > r.init.duration
  strikes = int(sum(np.sum(~stance[:-1, i] & stance[1:, i] & after) for i in range(2)))
  print(f"\n{robot}: stood {out['time_walked']:.2f} s of {duration:.2f} (initiation "
        f"{r.init.duration:.1f}), {strikes} touch-down(s) after initiation, fell {out['fell']}")
  assert strikes >= MIN_STRIKES, (out["time_walked"], strikes)
