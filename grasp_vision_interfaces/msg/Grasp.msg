# One ranked three-finger grasp.
uint32 rank                       # 0 is the best, over all objects
int32 object_id                   # CandidateObject.id
string kind                       # "squeeze", "expand" or "mixed"
string guarantee                  # "region", "reduced" or "point" (what was verified)
float64 mu_min                    # least friction coefficient at which it is force-closure
float64 score                     # ranking score within its guarantee tier, higher is better
float64[2] focus_px               # the point the three forces can meet at (u, v)
GraspContact[3] contacts
