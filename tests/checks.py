"""Checks shared by several test modules."""

from pathlib import Path

import mujoco

SKID_BOT = Path(__file__).parent / "fixtures" / "skid_bot" / "skid_bot.xml"


def skid_bot_copy(folder: Path, toml: str = "", kv: str = "5") -> Path:
    """The skid-steered fixture copied into `folder` with its wheel servos at `kv` and a
    description beside it: sensor_noise = 0.01 (no warning), then `toml`."""
    folder.mkdir(parents=True, exist_ok=True)
    xml = folder / "skid_bot.xml"
    xml.write_text(SKID_BOT.read_text().replace('kv="5"', f'kv="{kv}"'))
    (folder / "skid_bot.toml").write_text(f"sensor_noise = 0.01\n{toml}")
    return xml


def assert_every_element_named(model: mujoco.MjModel) -> None:
    """Every body, geom, joint, actuator, sensor, site and camera has a name."""
    for kind, count in [
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
    ]:
        for i in range(count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"


def paper_runs(cfg, seeds, robot: str = "unicycle") -> dict:
    """{seed: {algo: (log, metrics)}} of the paper's scenario in MuJoCo under SSA and SEA."""
    from sea_mujoco.experiments.episode import metrics
    from sea_mujoco.experiments.experiment import run_paper

    out = {}
    for seed in seeds:
        logs = {a: run_paper(cfg, a, seed, robot) for a in ("ssa", "sea")}
        out[seed] = {a: (log, metrics(log, cfg)) for a, log in logs.items()}
    return out
