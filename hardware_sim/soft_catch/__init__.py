"""The soft-catch-a-ball demo (thesis Sec. 3.4): WAM + palm board, thrower, catch controller."""
