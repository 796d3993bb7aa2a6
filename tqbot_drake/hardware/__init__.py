"""TQbot's hardware interface over LCM (the "On the robot" section of the README).

* `config`: the scenario's ``hardware`` section (Drake-free);
* `lcmtypes`: the command and status messages (``*.lcm``, Python from lcm-gen, `lcmgen`);
* `messages`: numpy ⇄ message helpers (Drake-free);
* `safety`: the bridge's command guard and safety supervisor (Drake-free);
* `a1_protocol`, `a1_emulator`: the Unitree A1 serial protocol and a motor emulator on a
  pseudo-terminal (Drake-free);
* `bridge`: the on-robot process, ``tqbot bridge --driver sim|a1`` (Drake-free but for the
  ``sim`` driver, `sim_driver`);
* `station`: ``make_station(scenario, hardware=True)``: the station's ports over LCM;
* `control`: ``tqbot control``, the walking controller as its own process, message-driven;
* `replay`: ``tqbot replay-log``; `demo`: ``tqbot lcm-demo``.

Nothing in this package's ``__init__`` imports Drake.
"""
