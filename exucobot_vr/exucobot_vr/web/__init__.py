"""The headset view: a WebXR page served by vr_sync, streaming the mirrored scene.

ROS-free: ``web_viewer_config`` (parameters), ``client_range`` (who may connect),
``scene_export`` (Exudyn graphics data → JSON primitives), ``viewer_messages`` (the protocol),
``latest_slot`` and ``message_budget`` (per-client decisions, time passed in) and
``viewer_server`` (HTTP + WebSocket on a thread of its own).
"""
