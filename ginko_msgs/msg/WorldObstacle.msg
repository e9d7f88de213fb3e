# A rectangular obstacle of the simulated world.
string name
Box box
