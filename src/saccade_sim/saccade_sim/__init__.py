"""Physically honest simulated stereo pan-tilt head: rig and scene models, renderer, PTU-D46 emulator on a pseudo-terminal."""

__all__: list[str] = []
