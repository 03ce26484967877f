"""acejax.mapping"""
