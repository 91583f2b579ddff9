"""The franka_bridge runtime: the 1 kHz control loop in its own process, and its shared memory.

    node process (rclpy)                      loop process (no rclpy)
    ReferenceSample ──▶ SampleRing ──────────▶ Streamer.offer → tick → backend.step
    user wrench, stop, recover ──▶ CommandSlot ─▶
    ◀── StateSlot (robot state, streamer stats, loop period histogram) ◀──
"""
