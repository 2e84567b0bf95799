"""Learned release policies: training (``train.train``), model selection on the validation suite
(``train.selection``; its episodes ``train.episodes``), the supervised reference
(``train.classifier``), the agent-as-policy adapter (``train.agents``) and the learning curves
(``train.curves``).

``train/`` sits above the env and below ``eval/``: it imports ``handover_gym`` only.  The env every
agent is trained on is ``ENV_ID``, the one place to change when the env's version moves.
"""

ENV_ID = "handover_gym/ShadowHandover-v2"
