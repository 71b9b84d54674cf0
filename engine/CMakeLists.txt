# The engine layer: the public context and error (engine/*.h), diagnostics probes (probe/), and
# the headless Vulkan compute internals (vulkan/). It knows no SLAM and sees no other layer.
vkslam_add_layer(engine SEES shader_id LINKS Vulkan::Headers Threads::Threads)
