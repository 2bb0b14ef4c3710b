"""Greedy rollouts of learned weights on queries, and the scores that compare them."""
