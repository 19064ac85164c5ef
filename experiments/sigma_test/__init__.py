"""The sigma test of protocol amendment 13: does HTRON gain over Gaussian Reinforce as the policy
scale sigma shrinks? (`make reproduce-sigma`.)"""
