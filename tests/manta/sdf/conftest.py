"""Small SDFormat files the sdf tests write for themselves (CI has no network, and no model
file is ever copied into the repository), and the locator of the real zoo."""
from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Callable

import pytest

from manta import sdf

#: how to fetch the real models (outside the repository) for tests/manta/sdf/test_build_zoo.py
ZOO_HINT = ("set MANTA_SDF_ZOO to a folder holding clones of PX4/PX4-SITL_gazebo-classic, "
            "PX4/PX4-gazebo-models and ArduPilot/ardupilot_gazebo: mkdir -p $MANTA_SDF_ZOO && "
            "cd $MANTA_SDF_ZOO && git clone --depth 1 https://github.com/PX4/PX4-SITL_gazebo-"
            "classic && git clone --depth 1 https://github.com/PX4/PX4-gazebo-models && git "
            "clone --depth 1 https://github.com/ArduPilot/ardupilot_gazebo (or put their "
            "models/ folders on GAZEBO_MODEL_PATH)")


@pytest.fixture(autouse=True)
def _fresh_cache() -> None:
    sdf._CACHE.clear()


@pytest.fixture
def write(tmp_path: Path) -> Callable[..., Path]:
    """write(name, text) -> the path of a dedented file under tmp_path."""
    def _write(name: str, text: str) -> Path:
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text).lstrip(), encoding="utf-8")
        return p
    return _write


def inertial(m: float, ixx: float, iyy: float, izz: float, pose: str = "0 0 0 0 0 0",
             ixy: float = 0.0, ixz: float = 0.0, iyz: float = 0.0) -> str:
    return (f"<inertial><pose>{pose}</pose><mass>{m}</mass><inertia><ixx>{ixx}</ixx>"
            f"<ixy>{ixy}</ixy><ixz>{ixz}</ixz><iyy>{iyy}</iyy><iyz>{iyz}</iyz><izz>{izz}</izz>"
            f"</inertia></inertial>")


#: motor model constants of the test quad (PX4's iris values)
K, KM, W_MAX, SCALE, ZERO_ARMED = 5.84e-06, 0.06, 1100.0, 1000.0, 100.0
BODY_MASS, ROTOR_MASS = 1.5, 0.005
ROTORS = ((0.13, -0.22, "ccw"), (-0.13, 0.22, "ccw"), (0.13, 0.22, "cw"), (-0.13, -0.22, "cw"))


def quad_text(*, extra: str = "") -> str:
    """A four-rotor quad in the classic zoo's style: rotor links on revolute joints spun by
    the motor model, the IMU plugin, the mavlink interface's control channels."""
    rotors, plugins, channels = [], [], []
    for i, (x, y, d) in enumerate(ROTORS):
        rotors.append(f"""
    <link name='rotor_{i}'><pose>{x} {y} 0.02 0 0 0</pose>
      {inertial(ROTOR_MASS, 1e-6, 1e-4, 1e-4)}
    </link>
    <joint name='rotor_{i}_joint' type='revolute'><child>rotor_{i}</child><parent>base_link</parent>
      <axis><xyz>0 0 1</xyz><limit><lower>-1e+16</lower><upper>1e+16</upper></limit></axis>
    </joint>""")
        plugins.append(f"""
    <plugin name='motor_{i}' filename='libgazebo_motor_model.so'>
      <jointName>rotor_{i}_joint</jointName><linkName>rotor_{i}</linkName>
      <turningDirection>{d}</turningDirection><timeConstantUp>0.0125</timeConstantUp>
      <timeConstantDown>0.025</timeConstantDown><maxRotVelocity>{W_MAX}</maxRotVelocity>
      <motorConstant>{K}</motorConstant><momentConstant>{KM}</momentConstant>
      <motorNumber>{i}</motorNumber><rotorDragCoefficient>0.000175</rotorDragCoefficient>
      <rollingMomentCoefficient>1e-06</rollingMomentCoefficient>
      <rotorVelocitySlowdownSim>10</rotorVelocitySlowdownSim>
    </plugin>""")
        channels.append(f"""
        <channel name='rotor{i + 1}'><input_index>{i}</input_index><input_offset>0</input_offset>
          <input_scaling>{SCALE}</input_scaling><zero_position_disarmed>0</zero_position_disarmed>
          <zero_position_armed>{ZERO_ARMED}</zero_position_armed>
          <joint_control_type>velocity</joint_control_type></channel>""")
    return f"""<?xml version='1.0'?>
<sdf version='1.6'>
  <model name='quad'>
    <link name='base_link'>
      {inertial(BODY_MASS, 0.029125, 0.029125, 0.055225)}
      <collision name='frame'><geometry><box><size>0.4 0.4 0.1</size></box></geometry></collision>
      <visual name='look'><geometry><box><size>0.4 0.4 0.1</size></box></geometry></visual>
    </link>
    <link name='imu_link'><pose>0 0 0.02 0 0 0</pose>{inertial(0.015, 1e-5, 1e-5, 1e-5)}</link>
    <joint name='imu_joint' type='revolute'><child>imu_link</child><parent>base_link</parent>
      <axis><xyz>1 0 0</xyz><limit><lower>0</lower><upper>0</upper></limit></axis></joint>
    {''.join(rotors)}
    {''.join(plugins)}
    <plugin name='imu' filename='libgazebo_imu_plugin.so'><linkName>imu_link</linkName>
      <gyroscopeNoiseDensity>0.0003394</gyroscopeNoiseDensity>
      <gyroscopeRandomWalk>3.8785e-05</gyroscopeRandomWalk>
      <accelerometerNoiseDensity>0.004</accelerometerNoiseDensity>
      <accelerometerRandomWalk>0.006</accelerometerRandomWalk>
    </plugin>
    <plugin name='mavlink_interface' filename='libgazebo_mavlink_interface.so'>
      <control_channels>{''.join(channels)}
      </control_channels>
    </plugin>
    {extra}
  </model>
</sdf>
"""


def model_folder(root: Path) -> Path:
    """`root/quad`, a model folder (model.sdf: `quad_text()`, and its model.config) that
    `model://quad` names once `root` is on GAZEBO_MODEL_PATH."""
    (root / "quad").mkdir()
    (root / "quad" / "model.sdf").write_text(quad_text(), encoding="utf-8")
    (root / "quad" / "model.config").write_text("<model><sdf>model.sdf</sdf></model>",
                                                encoding="utf-8")
    return root / "quad"


def zoo_models() -> Path | None:
    """A folder whose model folders include the zoo's (MANTA_SDF_ZOO, else GAZEBO_MODEL_PATH's
    first entry holding `iris`), or None."""
    root = os.environ.get("MANTA_SDF_ZOO")
    if root:
        return Path(root)
    for item in os.environ.get("GAZEBO_MODEL_PATH", "").split(os.pathsep):
        if item and (Path(item) / "iris").is_dir():
            return Path(item).parent
    return None
