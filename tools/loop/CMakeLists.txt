# tools/loop: the orchestration library between eval and the commands: the generate-a-
# scene-then-render step, generate, the closed loop, sweeps, experiments, the optimiser
# and its study worker, merge, detect and render of datasets. The `testbed` commands in
# tools/ are flags + one call of this library + printing.
add_library(testbed_loop STATIC
  scene_capture.cc      # one scene generated, rendered, sensed and written
  dataset_files.cc      # targets file, stats.json, preset knobs
  generate.cc           # a BOP dataset of generated scenes
  speed_bench.cc        # the generation speed table of `testbed bench-speed`
  run_identity.cc       # run identities, the folder-claiming rule of generate and merge
  closed_loop.cc        # generate -> detect -> score of bench / sweep / experiment
  sweep_knobs.cc        # the knobs of a sweep: valid keys, one knob applied, measured stats
  sweep.cc              # the closed loop over a grid of knobs, breaking points
  experiment.cc         # a paper experiment: spec, parser, arms x runs, pooled table
  optimizer.cc          # parameter sets, neighbours, objectives
  study.cc              # optimisation studies: init, enqueue, the worker, requeue
  merge.cc              # shards of one generate run merged into one dataset
  detect_dataset.cc     # a detector over a BOP dataset split, BOP results
  render_scene.cc       # one scene file rendered from every camera
  previews.cc           # preview PNGs (false-colour depth, instance ids)
)
target_include_directories(testbed_loop PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}> $<INSTALL_INTERFACE:include/testbed>)
set_source_files_properties(run_identity.cc PROPERTIES COMPILE_DEFINITIONS
                            TESTBED_VERSION="${PROJECT_VERSION}")
target_link_libraries(testbed_loop
  PUBLIC testbed_eval testbed_detectors testbed_sim testbed_scenes testbed_models testbed_core
         nlohmann_json::nlohmann_json opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs)
