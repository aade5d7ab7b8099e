"""speech_server: the robot's voice; utterances people in the world hear (§3.1.2)."""
