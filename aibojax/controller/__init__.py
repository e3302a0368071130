"""The AIBO Controller and scene editor (Impossibles 2007 report, chapter 9) in the browser.

- ``protocol``: the UDP wire format (status packets, HMAC-signed commands);
- ``udp``: the server beside the simulation and the client;
- ``scene``: scene files of the editor; ``world``: the C MuJoCo world of a scene;
- ``agents``: the per-robot ``tick(sensors) -> (command, telemetry)`` seam and the
  scripted stand-ins; ``loop_agents``: robots running the closed loop;
- ``recording``: recorded files (match replays, abstract match and scenario traces);
- ``session``: the live, real-time world with its ring buffer; ``debug_view``: one
  robot's camera and vision stages;
- ``app``: the browser client (viser); ``cli``: ``aibojax-controller``.

Sits above ``sim`` and ``match`` in the layering; nothing below imports it.
"""
