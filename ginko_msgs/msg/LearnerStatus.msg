# The learner's progress (topic /ginko/learner/status). An experience is acknowledged once it is
# learned and written to the run folder: a restarted learner restores every acknowledged one.
std_msgs/Header header
uint64 experiences        # experiences learned (and acknowledged)
uint64 last_step          # Configuration.step of the newest acknowledged experience
uint32 last_episode
uint64 misclassifications
uint64 repartitions
uint32 regions
uint64 model_version
uint64 refused            # experiences refused: duplicates, earlier steps, implausible values, foreign publishers
uint64 duplicates         # of those, repeats of an (episode, step) already admitted
uint64 steps_unseen       # steps the executor announced that never reached the learner (gaps)
