# One experience: the configuration before, the action executed, the configuration after, and
# the observed qualitative behaviour: the sign of change of every sensor (-1, 0 or +1).
Configuration before
string action
Configuration after
int8[] behaviour
