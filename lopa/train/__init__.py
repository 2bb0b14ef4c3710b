"""Training the learned agents: cloning from the exact expert (:mod:`lopa.train.clone`, DQfD losses in
:mod:`lopa.train.dqfd`), Double DQN (:mod:`lopa.train.dqn`), replay, exploration, demonstrations, logs,
and picking weights on val (:mod:`lopa.train.select`). The planners never import this package.
"""
