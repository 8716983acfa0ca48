"""Keys of the metadata the exporter writes into the ONNX graph (torch-free, read at inference)."""

#: metadata_props key holding the UNetConfig as JSON.
CONFIG_KEY = "croprow_unet_config"
