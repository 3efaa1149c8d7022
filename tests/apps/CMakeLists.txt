# Command-line behaviour: exit codes and one-line errors.
add_test(NAME Cli.VersionPrintsVersion COMMAND $<TARGET_FILE:vobj> --version)
set_tests_properties(Cli.VersionPrintsVersion PROPERTIES PASS_REGULAR_EXPRESSION "vobj ${PROJECT_VERSION}")
add_test(NAME Cli.UnknownSubcommandFails COMMAND $<TARGET_FILE:vobj> no-such-command)
set_tests_properties(Cli.UnknownSubcommandFails PROPERTIES WILL_FAIL TRUE)
add_test(NAME Cli.HelpListsSubcommands COMMAND $<TARGET_FILE:vobj> --help)
set_tests_properties(Cli.HelpListsSubcommands PROPERTIES PASS_REGULAR_EXPRESSION "Subcommands:")
# The layout benchmark's ceiling mode runs end to end on its generated field (no data needed).
add_test(NAME Cli.BenchLayoutCeilingRuns
         COMMAND $<TARGET_FILE:vobj> bench layout --ceiling --runs 1 --width 32 --height 32 --threads 1 --bricks 32
                 --views=+x --modes bricked/brick-wise bricked/brick-wise+simd)
set_tests_properties(Cli.BenchLayoutCeilingRuns PROPERTIES PASS_REGULAR_EXPRESSION "ceiling: 64\\^3 int16 field.*\\+x +32 bricked/brick-wise ")
# The kernel bound runs every case end to end (tiny sizes); a bad --bricks is a one-line error, exit 2.
add_test(NAME Cli.BenchBoundRuns COMMAND $<TARGET_FILE:vobj> bench bound --runs 1 --steps 2000 --bricks 1 1 1)
set_tests_properties(Cli.BenchBoundRuns PROPERTIES PASS_REGULAR_EXPRESSION "kernel bound: (no packet kernel|.*streaming, no prefetch)")
add_test(NAME Cli.BenchBoundBadBricksExitsTwo
         COMMAND sh -c "$<TARGET_FILE:vobj> bench bound --bricks 0 1 1 2>&1; test $? -eq 2")
set_tests_properties(Cli.BenchBoundBadBricksExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "bricks: 1 to 4096 bricks")
# A bad command-line value exits 2, as every typed error (CLI11's own codes are 100 and up), and
# the message names the option with a readable range.
add_test(NAME Cli.BadOptionValueExitsTwo
         COMMAND sh -c "$<TARGET_FILE:vobj> render none.json -o none.png --step inf 2>&1; test $? -eq 2")
set_tests_properties(Cli.BadOptionValueExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "step_mm inf is not a number from 0.001 to 1000 mm")
add_test(NAME Cli.NanStepIsRefused
         COMMAND sh -c "$<TARGET_FILE:vobj> render none.json -o none.png --step nan 2>&1; test $? -eq 2")
set_tests_properties(Cli.NanStepIsRefused PROPERTIES PASS_REGULAR_EXPRESSION "step_mm nan is not a number")
# Nothing lost: a write killed or stopped by a full disk keeps the previous file; an output equal
# to an input is refused (tests/apps/nothing_lost.sh says what each case checks).
foreach(case killed full scene convert)
  add_test(NAME Cli.NothingLost.${case}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/nothing_lost.sh ${case} $<TARGET_FILE:vobj>
                   ${PROJECT_SOURCE_DIR}/tests/regression/scenes/ball_shaded.json)
  set_tests_properties(Cli.NothingLost.${case} PROPERTIES PASS_REGULAR_EXPRESSION "ok: ${case}" FAIL_REGULAR_EXPRESSION "FAIL:")
endforeach()
# vobj register: bad options are one-line errors with exit 2, before anything is loaded.
add_test(NAME Cli.RegisterBadMetricExitsTwo
         COMMAND sh -c "$<TARGET_FILE:vobj> register none none -o none.json --metric bogus 2>&1; test $? -eq 2")
set_tests_properties(Cli.RegisterBadMetricExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "--metric: 'bogus' is not one of mi\\|ms\\|cc")
add_test(NAME Cli.RegisterNeedsAnOutput
         COMMAND sh -c "$<TARGET_FILE:vobj> register none none 2>&1; test $? -eq 2")
set_tests_properties(Cli.RegisterNeedsAnOutput PROPERTIES PASS_REGULAR_EXPRESSION "give -o T.json")
if(EXISTS ${VOBJ_SAMPLE_DATA_DIR}/phantoms/.complete)
  set(P ${VOBJ_SAMPLE_DATA_DIR}/phantoms)
  set(T ${CMAKE_CURRENT_BINARY_DIR}/register)
  # The phantom PET onto its CT (one Frame of Reference, refined): the transform as JSON, as an ITK
  # transform file and in a copy of the fusion scene's PET object.
  add_test(NAME Cli.RegisterPhantomPetOntoCtWritesJsonTfmAndScene
           COMMAND sh -c "mkdir -p ${T} && cp ${PROJECT_SOURCE_DIR}/sample_data/scenes/ct_pet_fusion.json ${T}/scene.json && \
$<TARGET_FILE:vobj> register ${P}/ct ${P}/pet -o ${T}/t.json --itk ${T}/t.tfm --apply-to ${T}/scene.json --object pet \
--refine --levels 2 --samples 4000 && grep -q '\"fixedFromMoving\"' ${T}/t.json && grep -q 'VersorRigid3DTransform_double_3_3' ${T}/t.tfm \
&& grep -q '\"matrix\"' ${T}/scene.json && echo REGISTER-OK")
  set_tests_properties(Cli.RegisterPhantomPetOntoCtWritesJsonTfmAndScene PROPERTIES PASS_REGULAR_EXPRESSION "frame \\+ optimised.*REGISTER-OK")
  add_test(NAME Cli.RegisterApplyToUnknownObjectExitsTwo
           COMMAND sh -c "mkdir -p ${T} && cp ${PROJECT_SOURCE_DIR}/sample_data/scenes/ct_pet_fusion.json ${T}/scene2.json && \
$<TARGET_FILE:vobj> register ${P}/ct ${P}/pet -o ${T}/t2.json --apply-to ${T}/scene2.json --object nobody -q 2>&1; test $? -eq 2")
  set_tests_properties(Cli.RegisterApplyToUnknownObjectExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "/objects: no object with id 'nobody'")
  # Every cardiac phase onto phase 0: one transform per time point, the chest stays in place.
  add_test(NAME Cli.RegisterSeriesMotionGivesOneTransformPerPhase
           COMMAND sh -c "mkdir -p ${T} && $<TARGET_FILE:vobj> register --series-motion ${P}/cardiac --reference 0 \
-o ${T}/motion.json --levels 1 --samples 2000 --iterations 30 -q && grep -c '\"timeIndex\"' ${T}/motion.json")
  set_tests_properties(Cli.RegisterSeriesMotionGivesOneTransformPerPhase PROPERTIES PASS_REGULAR_EXPRESSION "time point 9: shift.*\n10\n")
endif()
# vobj convert of a mosaic series: 4D NIfTI plus the dcm2niix-style sidecar naming the 4th dimension
# (skipped, code 77, without ../shared/data).
set(mosaic_dir "${VOBJ_SHARED_DATA_DIR}/siemens-mosaic-epi/dicom")
set(mosaic_out "${CMAKE_CURRENT_BINARY_DIR}/cli_mosaic")
add_test(NAME Cli.ConvertMosaicSeriesWritesSidecar
         COMMAND sh -c "test -d '${mosaic_dir}' || exit 77; mkdir -p '${mosaic_out}' && $<TARGET_FILE:vobj> convert '${mosaic_dir}' -o '${mosaic_out}/epi.nii' && cat '${mosaic_out}/epi.json'")
set_tests_properties(Cli.ConvertMosaicSeriesWritesSidecar PROPERTIES SKIP_RETURN_CODE 77
                     PASS_REGULAR_EXPRESSION "72x72x5 x 2.*\"FourthDimensionKey\": \"AcquisitionTime\"")
