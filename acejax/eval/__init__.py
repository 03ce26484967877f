"""acejax.eval"""
