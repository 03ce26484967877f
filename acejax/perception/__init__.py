"""acejax.perception"""
