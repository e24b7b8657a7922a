"""Small agents on a 4 m x 4 m box and a noisy walk to drive them (shared by agent tests)."""

import numpy as np
from gymnasium import spaces

from camp_mujoco.agents import HybridQAgent, make_quantizer

BOX = spaces.Box(np.zeros(2, np.float32), np.full(2, 4.0, np.float32))
ACTIONS = spaces.Discrete(3)


def box_agent(quantizer="grid", **kw) -> HybridQAgent:
    """A 4 x 4 grid or a small voda (K_max 12, novelty radius 0.8) agent; ``kw`` overrides
    the agent's settings."""
    params = dict(alpha=0.5, alpha_decay=0.9, epsilon=0.5, epsilon_decay=0.9, vq_every=0, seed=3)
    params.update(kw)
    q = (make_quantizer("grid", low=[0, 0], high=[4, 4], bins=[4, 4]) if quantizer == "grid"
         else make_quantizer("voda", dim=2, K_max=12, anneal_K_max=2, novelty_radius=0.8))
    return HybridQAgent(BOX, ACTIONS, q, **params)


def random_walk(agent, steps=400, seed=0):
    """Drive ``agent`` with 3 actions (east, north, back south-west) plus Gaussian noise;
    reaching x + y > 7 (the far corner) ends an episode with +10, every other step pays
    -0.1. Returns the agent."""
    rng = np.random.default_rng(seed)
    x = np.array([0.3, 0.3])
    for _ in range(steps):
        a = agent.act(x)
        x2 = np.clip(x + np.array([[0.35, 0.0], [0.0, 0.35], [-0.2, -0.2]])[a]
                     + rng.normal(0.0, 0.05, 2), 0.0, 4.0)
        done = bool(x2.sum() > 7.0)
        agent.observe(x, a, 10.0 if done else -0.1, x2, done)
        x = np.array([0.3, 0.3]) if done else x2
        if done:
            agent.end_episode()
    return agent
