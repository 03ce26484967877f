"""acejax.world"""
