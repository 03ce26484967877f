"""acejax.render"""
