"""The emulator's settings: rates, rendering and the scene."""

from __future__ import annotations

from dataclasses import dataclass, field

from gadp_stack.sim.scene import SceneConfig


@dataclass(frozen=True)
class SimConfig:
    """Rates and rendering of the emulator; validated at construction."""

    action_period_s: float = 0.5
    servo_hz: float = 100.0
    camera_hz: float = 5.0
    render: bool = True
    point_count: int = 2048
    # Also compute the point cloud with the robot's own points removed (see `Camera.robot_mask`).
    self_filter: bool = False
    # Render the wrist RGB image (the policy reads it only in the no-G* ablation).
    wrist_rgb: bool = True
    # Render the fixed camera's RGB image (the DP baseline reads it; demonstrations record it).
    front_rgb: bool = False
    # Replace the wrist depth pixels that see the robot itself (the mounted gripper, its adapter)
    # by the depth of the scene behind them (the median of the other pixels) before anything
    # reads the image. GG-CNN is trained with the base gripper only; a gripper whose body fills a
    # quarter of the wrist view (a 2F-85 on a long adapter) drove its quality under G*'s 0.7 on
    # the object, leaving G* blank (README, "Wrist self-filter").
    wrist_self_filter: bool = True
    # Start each episode from a random TCP offset of the home pose (demonstrations only).
    randomize_start: bool = False
    # Turn the tool about its downward axis by the action's yaw (a[5]; roll and pitch stay held).
    # Off, every rotation is held, as in the reference implementation and the demonstrations:
    # a policy's near-zero rotation outputs then move nothing.
    tool_yaw: bool = False
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        steps = self.action_period_s * self.servo_hz
        if not (0.05 <= self.action_period_s <= 5.0):
            raise ValueError(f"sim.action_period_s = {self.action_period_s}: expected 0.05..5 s")
        if not (self.servo_hz >= 100.0 and abs(steps - round(steps)) < 1e-9):
            raise ValueError(
                f"sim.servo_hz = {self.servo_hz}: at least 100 Hz, a whole number of ticks per action"
            )
        if not (0.5 <= self.camera_hz <= 30.0):
            raise ValueError(f"sim.camera_hz = {self.camera_hz}: expected 0.5..30 Hz")
        if not (16 <= self.point_count <= 16384):
            raise ValueError(f"sim.point_count = {self.point_count}: expected 16..16384")
