# One monitored action of a plan: execute action while in the OQB until next_region is entered.
string action
Box oqb                   # Orthogonal-Qualitative Backprojection the action is executed in
int8[] expected_behaviour # behaviour of the characteristic region the OQB came from
Box next_region           # the region to reach next: the next step's OQB, or the goal
uint32 region_id          # the characteristic region the OQB was taken from
float64 expected_steps    # estimated action steps (quantitative extension; 0 when unknown)
