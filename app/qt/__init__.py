"""The Qt tier: thin widgets that show the state and set it; they never call each other."""
