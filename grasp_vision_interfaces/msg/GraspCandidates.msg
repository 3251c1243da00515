# The detector's grasp candidates for one image (the typed form of the JSON document of
# detect_image --json, schema grasp_vision/candidates/1).
std_msgs/Header header            # the image's stamp and camera optical frame
string schema                     # "grasp_vision/candidates/1"
uint32 width                      # image size (pixels)
uint32 height
float64 object_plane_depth_m      # camera to object plane used for the metric points (m)
TablePlane table
CandidateObject[] objects
Grasp[] grasps                    # best first
float64 processing_ms             # the detector core's time for this image
