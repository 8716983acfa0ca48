"""What runs on the robot: the image-to-row pipeline (segmentation mask -> triangle scan ->
end of row), the ExG baseline and the overlay. No ROS imports."""
