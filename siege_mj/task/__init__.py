"""The siege problem with no RL API: the task loop, capture geometry, observations, reward terms,
the scripted evader and the seeded scenarios."""
