"""`pleura study` and `pleura report`: an unattended, reproducible exam study on the
lockstep clock."""
