# A characteristic region of an action: a box of configuration space in which the action exhibits
# one qualitative behaviour, with a summary of the sensor data seen in it.
string action
uint32 id                 # unique among the action's current regions
Box box
int8[] behaviour          # the region's qualitative behaviour: one sign (-1, 0, +1) per sensor
uint32 data_count         # sensor data held by the region
uint32 support            # of those, how many showed the region's behaviour
float64 purity            # support / data_count (1 for a region without data)
bool marked_incorrect     # a datum was misclassified here and the region awaits repartitioning
float64[] change_mean     # mean change of each sensor per step in this region (quantitative)
float64[] change_std      # standard deviation of that change
Box data_box              # bounding box of the region's data (empty bounds without data):
                          # where the region's behaviour was actually seen
