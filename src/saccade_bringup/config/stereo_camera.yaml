# Defaults of the stereo_camera node (saccade_stereo_camera), ROS 2 parameter-file format:
#   ros2 run saccade_stereo_camera stereo_camera --ros-args --params-file config/stereo_camera.yaml
# Other sources: -p source:=side_by_side -p device:=/dev/video0;
#   -p source:=video_files -p left:=l.avi -p right:=r.avi -p loop:=true;
#   -p source:=image_folders -p left:=dir/left -p right:=dir/right.
/**:  # the node this file is given to, in any namespace (a bare `stereo_camera:` key would match only /stereo_camera)
  ros__parameters:
    source: v4l2_pair               # v4l2_pair | side_by_side | video_files | image_folders
    left: "0"                       # device index or path, video file or folder
    right: "1"
    device: ""                      # the side_by_side device
    loop: false
    encoding: mono8                 # mono8 | bgr8 | rgb8
    width: 0                        # requested device format (0: the device's default)
    height: 0
    fps: 0.0
    rate_hz: 15.0
    image_reliability: reliable     # reliable | best_effort (a reliable writer also serves sensor-data subscribers)
    capture_mode: stream            # stream | on_request (publish a pair only when asked on stereo/trigger) | stream_and_request
    compressed_format: png          # .../image_raw/compressed: png (lossless) | jpeg
    jpeg_quality: 90
    # camera_info_manager's URLs: package://<pkg>/<path> (the package's installed share, else its source),
    # file:///<path>; or a path, relative to this config/ directory (never to the working directory)
    left_calibration: package://saccade_bringup/config/camera_info/bumblebee_ptu_d46_left.yaml
    right_calibration: package://saccade_bringup/config/camera_info/bumblebee_ptu_d46_right.yaml
    left_frame_id: left_camera_optical_frame    # the robot model's optical frames (saccade_description)
    right_frame_id: right_camera_optical_frame
    reopen_backoff_s: 0.5
    max_backoff_s: 10.0
