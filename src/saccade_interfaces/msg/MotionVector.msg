# One feature correspondence observed across a saccade (paper eq. 3, the 4 outputs and their inputs).
# Pixel coordinates are REP-style image coordinates: origin at the top-left corner of the image,
# x to the right, y down, in pixels (sub-pixel floats).
float32 left_before_x    # left image, before the saccade (px)
float32 left_before_y    # (px)
float32 right_before_x   # right image, before the saccade (px)
float32 right_before_y   # (px)
float32 left_after_x     # left image, after the saccade (px); NaN when not observed
float32 left_after_y     # (px)
float32 right_after_x    # right image, after the saccade (px); NaN when not observed
float32 right_after_y    # (px)
