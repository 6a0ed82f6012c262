"""Task layer: what learning agents see and do (actions, observations, rewards, episode
ends), built on the simulation layer, and the option presets every adapter shares."""
