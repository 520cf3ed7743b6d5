"""Frame proposal: policies and the scripted operator."""
