"""email_server: the robot's mail in (NEW-EMAIL? / LAST-EMAIL) and out (EXECUTE-SPEECH-ACT :EMAIL)."""
