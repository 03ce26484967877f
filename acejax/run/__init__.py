"""acejax.run"""
