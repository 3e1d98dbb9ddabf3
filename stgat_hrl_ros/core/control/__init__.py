"""Control (paper III-B): Stanley/PI tracker, WCSAC controller (eqs. 6, 7, 9), the safety shields."""
