# The learned model: every action's characteristic regions (latched on /ginko/model).
std_msgs/Header header
string[] sensor_names
string[] actions
CharacteristicRegion[] regions
float64[] known_lower     # sensor extremes known to the robot (the outer rectangle of the paper)
float64[] known_upper
uint64 experiences        # experiences learned from
uint64 misclassifications # data that contradicted the region they fell in
uint64 repartitions       # regions repartitioned so far
string repartitioning     # complete | incremental
string consistency        # active | passive
string boundary           # conservative | liberal
uint64 version            # incremented whenever the model changes
