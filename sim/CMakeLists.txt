# sim: Embree ray caster, exact ground truth, OSMesa rasteriser, BOP dataset I/O.
add_library(testbed_sim
  renderer.cc            # Embree renderer + ground truth
  path_tracer.cc         # photoreal colour: path tracer, metallic-roughness BSDF, lights
  denoise.cc             # edge-avoiding a-trous denoiser of photoreal renders
  scene_gltf.cc          # scene export as glTF 2.0 (testbed export-scene)
  image_quality.cc       # PSNR and SSIM against a reference render (testbed realism)
  gl_rasterizer.cc       # OSMesa cross-check / preview rasteriser
  bop_writer.cc          # BOP dataset writer
  bop_reader.cc          # BOP dataset reader
  bop_common.cc          # BOP JSON text, id keys, COCO RLE (shared by writer and reader)
  png_encode.cc          # PNG encoder on libdeflate (the writer's images)
  depth_cloud.cc         # depth image to organised point cloud with normals
  occlusion_targeting.cc # layouts with targets' visib_fract in a range
  scene_stats.cc         # per-frame statistics: visibility, clutter (Canny), distances
  false_colour.cc        # depth / invalid-reason / id pictures for people (previews, viewer)
  lens.cc                # Brown-Conrady distortion, ray tables
  color_camera.cc        # colour camera noise pipeline (SENSORS.md 4)
  stereo_matching.cc     # faithful stereo: IR pair + dot pattern + StereoSGBM
  sensor.cc              # SensorSimulator and the ideal model (SENSORS.md)
  sensor_preset.cc       # strict parse of sensor presets (assets/sensors/README.md)
  sim_json.cc            # range-checked reads on the core JSON reader (sim-internal)
  sensor_structured_light.cc # Kinect v1 / structured light depth model
  sensor_tof.cc          # time-of-flight depth model
  sensor_stereo.cc       # cheap stereo depth model (faithful: stereo_matching.cc)
  fidelity.cc            # the sensor fidelity scenes and measures (SENSORS.md 7; tools/sensor_fidelity, tests)
)
target_include_directories(testbed_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
# libdeflate: whole-buffer DEFLATE for the PNG encoder (png_encode.cc).
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
target_link_libraries(testbed_sim
  PUBLIC testbed_models testbed_scenes opencv_core
  PRIVATE embree TBB::tbb PkgConfig::OSMESA PkgConfig::LIBDEFLATE nlohmann_json::nlohmann_json
          opencv_imgproc opencv_imgcodecs opencv_calib3d Threads::Threads)

