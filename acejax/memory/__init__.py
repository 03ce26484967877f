"""acejax.memory"""
