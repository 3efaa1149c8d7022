# Image regression (f3d style): one line per case,
#   vobj_image_test(NAME SCENE WIDTH HEIGHT THRESHOLD [RENDERER name] [BASELINE name])
# renders tests/regression/scenes/SCENE through the library (renderer "reference" by default) and
# compares it with baselines/NAME.png (or baselines/BASELINE.png). Metric: RMSE over the four 8-bit RGBA channels of all pixels, in 8-bit
# units (0..255), after compositing over the scene background (image_io.h); pass when
# RMSE <= THRESHOLD. A missing baseline writes baselines/NAME.new.png and fails; a failure writes
# NAME.reference.png, NAME.output.png and NAME.diff.png into ${CMAKE_CURRENT_BINARY_DIR}/images.
# Scenes use phantom sources only, so the cases need no data files.
add_executable(vobj-image-test image_test.cpp)
target_link_libraries(vobj-image-test PRIVATE vobj::render vobj::warnings)

set(VOBJ_REGRESSION_DIR ${CMAKE_CURRENT_SOURCE_DIR})
function(vobj_image_test name scene width height threshold)
  cmake_parse_arguments(I "" "RENDERER;BASELINE" "" ${ARGN})
  if(NOT I_RENDERER)
    set(I_RENDERER reference)
  endif()
  if(NOT I_BASELINE)
    set(I_BASELINE ${name})
  endif()
  add_test(NAME Image.${name}
           COMMAND vobj-image-test --scene ${VOBJ_REGRESSION_DIR}/scenes/${scene}
                   --baseline ${VOBJ_REGRESSION_DIR}/baselines/${I_BASELINE}.png
                   --out-dir ${CMAKE_CURRENT_BINARY_DIR}/images
                   --width ${width} --height ${height} --threshold ${threshold} --renderer ${I_RENDERER} --name ${name})
  set_tests_properties(Image.${name} PROPERTIES LABELS "image")
endfunction()

# Thresholds: the baselines come from this code on x86-64 with GCC -O3. Another compiler or FMA
# contraction changes float round-off, which flips the 8-bit rounding of a few pixels (RMSE well
# below 0.5); a real change of sampling, classification, shading or compositing order moves RMSE
# by several units. So 1.0 unless a case says otherwise.
# One shaded float ball: specular highlight and smooth falloff, the simplest end-to-end check.
vobj_image_test(ball_shaded ball_shaded.json 128 128 1.0)
# Two overlapping objects of different voxel types: compositing order and the mixed-type path.
vobj_image_test(overlap_order overlap_order.json 128 128 1.0)
# Labels and per-region transfer functions; int16 noise makes many thin features, allow 1.5.
vobj_image_test(torso_regions torso_regions.json 128 128 1.5)
# Clip planes in object space, anisotropic scale + rotation, orthographic camera, opacity unit 2.
vobj_image_test(clip_scale_ortho clip_scale_ortho.json 128 128 1.0)
# Two cardiac phases cut open: clip plane through a shell, ends of the cavity.
vobj_image_test(cardiac_pair cardiac_pair.json 128 128 1.0)
# Odd size (tiles cut at the border), same scene: a tiling bug shows as a seam.
vobj_image_test(ball_shaded_odd ball_shaded.json 77 53 1.0)
# The segmented renderer must match the reference baselines (invariant 1: same samples).
if(EXISTS ${PROJECT_SOURCE_DIR}/render/include/vobj/render/renderers/segmented_renderer.h)
  # Same tolerances: the method changes which samples are skipped (none visible), not their values.
  foreach(case ball_shaded overlap_order clip_scale_ortho cardiac_pair)
    vobj_image_test(${case}_segmented ${case}.json 128 128 1.0 RENDERER segmented BASELINE ${case})
  endforeach()
  vobj_image_test(torso_regions_segmented torso_regions.json 128 128 1.5 RENDERER segmented BASELINE torso_regions)
endif()

# vobj render: exit codes, one-line errors, outputs.
set(VOBJ_CLI_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
set(VOBJ_CLI_OUT ${CMAKE_CURRENT_BINARY_DIR}/cli)
file(MAKE_DIRECTORY ${VOBJ_CLI_OUT})
file(WRITE ${VOBJ_CLI_OUT}/bad_alpha.json
     "{\"version\": 1, \"sources\": [{\"id\": \"b\", \"phantom\": {\"generator\": \"ball\", \"dims\": [8, 8, 8]}}],\n"
     " \"objects\": [{\"id\": \"o\", \"source\": \"b\", \"transfer\": [[0, 1, 1, 1, 0], [100, 1, 1, 1, 2]]}]}\n")
file(WRITE ${VOBJ_CLI_OUT}/broken.json "{\"version\": 1,\n \"sources\": [\n")
add_test(NAME Cli.RenderWritesPngNpyAndStats
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_REGRESSION_DIR}/scenes/ball_shaded.json;-o;${VOBJ_CLI_OUT}/ball.png;--float;${VOBJ_CLI_OUT}/ball.npy;--stats;${VOBJ_CLI_OUT}/ball.stats.json;--width;32;--height;24;--renderer;reference;--threads;2"
                 "-DEXPECT_FILES=${VOBJ_CLI_OUT}/ball.png;${VOBJ_CLI_OUT}/ball.npy;${VOBJ_CLI_OUT}/ball.stats.json"
                 -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderMalformedSceneNamesThePointer
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_CLI_OUT}/bad_alpha.json;-o;${VOBJ_CLI_OUT}/x.png"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=scene error: .*bad_alpha.json: /objects/0/transfer/1/4: alpha"
                 -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderInvalidJsonFails
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_CLI_OUT}/broken.json;-o;${VOBJ_CLI_OUT}/x.png"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=scene error: .*broken.json: invalid JSON at line" -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderMissingSceneFails
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_CLI_OUT}/no-such.json;-o;${VOBJ_CLI_OUT}/x.png"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=io error: .*no-such.json" -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderUnknownRendererFails
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_REGRESSION_DIR}/scenes/ball_shaded.json;-o;${VOBJ_CLI_OUT}/x.png;--renderer;magic"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=unknown renderer 'magic'" -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderWithoutOutputFails
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_REGRESSION_DIR}/scenes/ball_shaded.json"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=nothing to write" -P ${VOBJ_CLI_SCRIPT})
add_test(NAME Cli.RenderUnwritableOutputFails
         COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${VOBJ_REGRESSION_DIR}/scenes/ball_shaded.json;-o;/nonexistent-dir/x.png;--width;8;--height;8"
                 -DEXPECT_FAIL=ON "-DSTDERR_REGEX=io error: .*/nonexistent-dir/x.png" -P ${VOBJ_CLI_SCRIPT})

# The harness itself: a different scene against a baseline must fail (and write the diff images).
vobj_image_test(harness_detects_change overlap_order.json 128 128 1.0 BASELINE ball_shaded)
set_tests_properties(Image.harness_detects_change PROPERTIES WILL_FAIL TRUE)

# The demo scenes read the vobj-phantoms DICOM / NIfTI files through vobj::io (when prepared).
if(EXISTS ${PROJECT_SOURCE_DIR}/sample_data/out/phantoms/.complete)
  foreach(scene ct_torso ct_pet_fusion cardiac_phases organ_ghost)
    add_test(NAME Cli.RenderDemo.${scene}
             COMMAND ${CMAKE_COMMAND} "-DCMD=$<TARGET_FILE:vobj>;render;${PROJECT_SOURCE_DIR}/sample_data/scenes/${scene}.json;-o;${VOBJ_CLI_OUT}/${scene}.png;--width;48;--height;32;--renderer;reference"
                     "-DEXPECT_FILES=${VOBJ_CLI_OUT}/${scene}.png" -P ${VOBJ_CLI_SCRIPT})
  endforeach()
endif()
