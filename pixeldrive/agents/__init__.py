"""Learning agents: replay memory, exploration, and the DQN/DDPG/TD3 algorithms."""
