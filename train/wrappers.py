"""Training-only env wrappers (never used in evaluation: the harness plays the unchanged env).

``CollapseAfterRelease``: once the hand has let go, every later action is ignored by the env
(``ShadowHandoverEnv`` docstring, Action Space), so the steps between the release and the outcome
carry no decision.  The wrapper plays them inside the release step and returns the outcome's reward
there: the return of every episode is unchanged, but the terminal reward lands on the transition
that caused it instead of 20-200 steps later, where discounting and the value function's errors
blur the credit (the one-terminal-reward problem of this task).
"""

from __future__ import annotations

import gymnasium as gym

HOLD = 0


class CollapseAfterRelease(gym.Wrapper):
    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        total = reward
        while info.get("released") and not (terminated or truncated):
            observation, reward, terminated, truncated, info = self.env.step(HOLD)
            total += reward
        return observation, total, terminated, truncated, info
