"""acejax.policy"""
