"""Robot backends behind one interface (`backend.RobotBackend`): the mock Panda (`mock_panda`),
later panda-py and pylibfranka; `stop_ramp` brings a command to rest within the limits."""
