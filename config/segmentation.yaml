# segmentation_node private parameters (loaded into ~). Units in brackets.

# Model: an .onnx file (backend onnx), a model.pt checkpoint (backend torch) or a model folder
# holding both; "" = the shipped models/unet16/model.onnx. The launch file's `model` arg sets it.
# [path string]
model: ""
# Inference backend: "onnx" (ONNX Runtime, CPU, default) or "torch" (needs torch + model.pt). [string]
backend: onnx
# Inference threads. [threads, 1..64]
threads: 2
# Input subscriber queue; 1 keeps only the newest frame (live camera). [messages, >= 1]
queue_size: 1
# Minimum period between repeated warnings about bad input. [s, > 0]
warn_period: 5.0
# Camera message type: "auto" (CompressedImage when the topic ends in /compressed, else whatever
# the publisher sends: sensor_msgs/Image or CompressedImage), "raw" or "compressed" (JPEG/PNG,
# decoded in the node with OpenCV). [string]
image_transport: auto
# Warn, naming the topic and what is published instead, when no image arrived for this long. [s, > 0]
input_timeout: 5.0
