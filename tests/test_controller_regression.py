"""The controller step gives today's answers on recorded inputs (to 1e-9).

The inputs and outputs were recorded from closed-loop numeric episodes by
scripts/record_controller_regression.py on the shipped unicycle; the replay is
open loop on the same robot, so any change in the belief, the rows, the tiers or the
QP shows up here as a difference in u.
"""

from pathlib import Path

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.control.controller import SafetyController
from sea_mujoco.world.scene import World

DATA = np.load(Path(__file__).parent / "data" / "controller_regression.npz")
CASES = sorted({key.split("/")[0] for key in DATA.files})


@pytest.mark.parametrize("case", CASES)
def test_replay_matches_the_recording(case):
    rec = {key.split("/")[1]: DATA[key] for key in DATA.files if key.startswith(case + "/")}
    cfg = Config.paper() if case.startswith("paper") else Config()
    algorithm = case.split("_")[-2]
    robot = World("unicycle", 1, cfg=cfg).robot  # the recording's (its rows and box)
    ctrl = SafetyController(cfg, rec["y_h"].shape[1], algorithm, rec["goals"])
    for k in range(len(rec["u"])):
        out = ctrl.step(rec["x_r"][k], robot, rec["y_h"][k], rec["u_ref"][k])
        assert out.status == rec["status"][k], k
        assert out.evasive == rec["evasive"][k], k
        np.testing.assert_allclose(out.u, rec["u"][k], rtol=0, atol=1e-9, err_msg=f"step {k}")
        np.testing.assert_allclose(out.safe_set.S, rec["S"][k], rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(np.isinf(out.safe_set.phi), np.isinf(rec["phi"][k]))
        seen = np.isfinite(rec["phi"][k])
        np.testing.assert_allclose(out.safe_set.phi[seen], rec["phi"][k][seen], atol=1e-9)
    assert (rec["phi"] >= 0).any(), "the case must exercise active rows"
