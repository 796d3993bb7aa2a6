"""TQbot's hardware interface over LCM (the "On the robot" section of the README).

* `safety`: the bridge's command guard and safety supervisor (Drake-free);
* `drivers`: the A1 motor chains on their serial ports (Drake-free);
* `bridge`: the on-robot process, ``tqbot bridge --driver sim|a1`` (Drake-free but for the
  ``sim`` driver, `sim_driver`);
* `realtime`: real-time scheduling for the loops' run only;
* `control`: ``tqbot control``, the walking controller as its own process, message-driven;
* `replay`: ``tqbot replay-log``; `demo`: ``tqbot lcm-demo``.

The wire format both ends share (the messages, the A1 protocol, the hardware configuration)
is `tqbot_drake.wire`; ``make_station(scenario, hardware=True)`` (the station's ports over LCM)
is `tqbot_drake.hardware_station`, in the robot layer beside the simulated station.

Nothing in this package's ``__init__`` imports Drake.
"""
