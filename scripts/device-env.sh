# Sourced by the device scripts: the Vulkan loader from .gl/ (the device image has the NVIDIA ICD
# but no loader) and the NVIDIA driver's ICD. See scripts/device-bench.sh for how to prepare .gl/.
for f in .gl/*.deb; do dpkg -x "$f" /; done
ldconfig
export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
export LD_LIBRARY_PATH=/usr/local/nvidia/lib64:${LD_LIBRARY_PATH:-}
