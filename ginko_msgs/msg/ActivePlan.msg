# The plan being executed (latched topic /ginko/active_plan), so monitors and tools can follow it.
std_msgs/Header header
uint64 plan_id            # new id for every plan; patch plans keep the id and increment revision
uint32 revision           # 0 for the first plan, +1 for every patch plan spliced in
Box goal
PlanStep[] steps
uint32 index              # the step being executed
bool active               # false once the plan ended (goal reached, failed or cancelled)
