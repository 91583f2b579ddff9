"""The headset view: a WebXR page served by vr_sync, streaming the mirrored scene.

ROS-free. What the page gets: ``scene_export`` (Exudyn graphics data → JSON primitives, once),
``frame_stream`` (each frame tick's content), ``viewer_messages`` (the protocol, both ways).
Who may connect and how much: ``web_viewer_config`` (the ``web.*`` parameters),
``client_range``, ``message_budget``, ``latest_slot`` (time passed in). Serving:
``viewer_server`` (HTTP + WebSocket on a thread of its own), ``certificate`` (HTTPS).
The headset's space: ``registration`` (one touch of the knob → robot base). ``web_viewer``
ties them to the mirror scene for vr_sync.
"""
