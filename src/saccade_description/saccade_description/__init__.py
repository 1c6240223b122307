"""The head's robot model (URDF/xacro generated from a rig file), its TF, and the self-calibrated (learned) camera frames."""

__all__: list[str] = []
