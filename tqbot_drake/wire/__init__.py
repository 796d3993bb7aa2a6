"""The robot's wire format: what the robot's computer and the desktop share (Drake-free).

* `config`: the scenario's ``hardware`` section, its motor order and limits;
* `lcmtypes`: the command and status messages (``*.lcm``, Python from lcm-gen, `lcmgen`);
* `messages`: numpy ⇄ message helpers;
* `a1_protocol`, `a1_emulator`: the Unitree A1 serial protocol and a motor emulator on a
  pseudo-terminal.

This folder is the foundation layer's (`tqbot_drake.layers`): the on-robot bridge
(`tqbot_drake.hardware.bridge`), the simulated station's LCM twin
(`tqbot_drake.hardware_station`) and the scenario tree all import it, and it imports nothing of
the package above `errors` and `atomic`.
"""
