"""acejax.tasks"""
