"""The HIL contract between the simulator and flight software, and its lockstep barrier."""
