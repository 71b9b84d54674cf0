// Per-voxel math of TSDF fusion (kernels/volume/tsdf_volume.h): one source for the CPU twin and
// the shaders. No buffer access here: the callers find the voxel's pixel and pass its values.
#ifndef VKSLAM_TSDF_GLSL
#define VKSLAM_TSDF_GLSL

// A voxel whose centre lies at camera depth voxel_z_m, seen through a pixel that measured
// measured_m (both metres): its truncated signed distance in units of the truncation,
// (measured - z) / truncation, at most 1 (free space in front of the surface; negative behind
// it). Projective (along the optical axis, as KinectFusion and Open3D measure it).
float TsdfObservation(float measured_m, float voxel_z_m, float truncation_m) {
  return min(1.0f, (measured_m - voxel_z_m) / truncation_m);
}

// Beyond one truncation behind the surface nothing is known: such voxels are left alone.
bool TsdfObserved(float observation) { return observation >= -1.0f; }

// The weighted running mean of a voxel after adding an observation with weight w (1 to
// integrate a frame, -1 to take the same frame out again): (value, weight). The weight is held
// at max_weight when integrating, so that the map keeps adapting; taking a frame out is exact
// only while the voxel's weight stayed below that cap. A voxel whose weight falls to 0 is
// unobserved again: (0, 0).
vec2 TsdfRunningMean(float value, float weight, float observation, float w, float max_weight) {
  float total = weight + w;
  if (total <= 0.0f) return vec2(0.0f, 0.0f);
  return vec2((value * weight + observation * w) / total, min(total, max_weight));
}

// The colour's running mean with the same weights (channels in [0, 1]).
vec3 TsdfColourMean(vec3 colour, float weight, vec3 observation, float w) {
  float total = weight + w;
  if (total <= 0.0f) return vec3(0.0f, 0.0f, 0.0f);
  return (colour * weight + observation * w) / total;
}

#endif  // VKSLAM_TSDF_GLSL
