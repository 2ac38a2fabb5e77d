# The recording set-up of the thesis (section 5.1), for python -m apps.extract
# (frontend.video.calibration.VideoCalibration; unknown keys are refused).
#
# Frames: C is the colour camera's optical frame (x right, y down in the image,
# z along the optical axis away from the camera); T is the table frame of the
# motion-capture track (z up, origin on the table surface); D is the camera
# frame the demonstration's hand channels are written in. Units: metres,
# seconds, pixels; angles in degrees where the key says deg.
#
# An Azure Kinect's colour camera at 1280 x 720 px, 0.40 m above the table
# origin, looking straight down. The intrinsics are typical values of that
# camera (90 degree horizontal field of view), not a measured device: replace
# this file with one python -m apps.calibrate writes from views of a printed
# ChArUco board (intrinsics, lens distortion, X_TC, reprojection error), or
# with your device's factory calibration (the Azure Kinect SDK reports it).

intrinsics:
  width: 1280        # px
  height: 720        # px
  fx: 605.0          # focal length in px
  fy: 605.0          # px
  cx: 639.5          # principal point, px (pixel centres at integers)
  cy: 359.5          # px
  # lens distortion, OpenCV's model [k1, k2, p1, p2] or [k1, k2, p1, p2, k3]
  # (unitless); empty: none (pinhole images). Landmarks are undistorted with it.
  distortion: []

# X_TC: the camera frame C in the table frame T: translation p_TC (m), then the
# rotation R_TC as roll, pitch, yaw (deg, R = Rz(yaw) Ry(pitch) Rx(roll)).
# Looking straight down: C's z axis is -z_T, its y axis -y_T.
X_TC:
  translation: [0.0, 0.0, 0.40]
  rotation: !Rpy { deg: [180.0, 0.0, 0.0] }

# X_TD: the demonstration's camera frame D in T (default: the camera the
# classifier was trained with, classification.synthesize: 0.40 m above T's
# origin looking straight down, the same as C here). Set it to X_TC to write
# the hand channels in the real camera's frame instead.
X_TD:
  translation: [0.0, 0.0, 0.40]
  rotation: !Rpy { deg: [180.0, 0.0, 0.0] }

# The motion-capture clock minus the video's clock at the same instant (s):
# t_track = t_video + clock_offset. python -m apps.extract --estimate-offset
# estimates it from the recording instead (and ignores this value).
clock_offset: 0.0

# Depth images (--depth): metres per count (Azure Kinect: millimetres) and the
# odd window (px) whose median valid depth is taken at each landmark.
depth_unit: 0.001
depth_window: 5

# MediaPipe Hands: model_complexity 0 (lite) or 1 (full); confidences in [0, 1].
detector:
  model_complexity: 1
  min_detection_confidence: 0.5
  min_tracking_confidence: 0.5
