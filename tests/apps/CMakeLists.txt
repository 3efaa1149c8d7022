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
  # The PET object goes onto the CT object's own (known, non-identity) transform.
  add_test(NAME Cli.RegisterApplyToComposesWithTheFixedObjectsTransform
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_apply_to.py $<TARGET_FILE:vobj> ${P} ${T}/apply_to)
  set_tests_properties(Cli.RegisterApplyToComposesWithTheFixedObjectsTransform PROPERTIES
                       PASS_REGULAR_EXPRESSION "APPLY-TO-OK" FAIL_REGULAR_EXPRESSION "FAIL")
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
# vobj animate: every frame written, the per-frame stats say a transform-and-camera animation
# rebuilt nothing after the first frame; --frames outside the animation and --video without
# ffmpeg are one-line errors with exit 2 (the latter before any frame is rendered).
set(A ${CMAKE_CURRENT_BINARY_DIR}/animate)
set(ASCENE ${CMAKE_CURRENT_SOURCE_DIR}/scenes/animate_ball.json)
add_test(NAME Cli.AnimateWritesEveryFrameAndRebuildsNothing
         COMMAND sh -c "rm -rf ${A}/frames && $<TARGET_FILE:vobj> animate ${ASCENE} -o ${A}/frames --stats ${A}/stats.json -q && \
ls ${A}/frames | grep -c '^frame_000[01][0-9].png$' && \
python3 -c \"import json; f=json.load(open('${A}/stats.json'))['frames']; print('rebuilt', int(sum(x['derived_builds'] + x['visibility_builds'] + x['bricks_filled'] for x in f[1:])))\"")
set_tests_properties(Cli.AnimateWritesEveryFrameAndRebuildsNothing PROPERTIES PASS_REGULAR_EXPRESSION "11 frames \\(0 to 10\\) of 48x40 at 10 fps.*\n11\nrebuilt 0\n")
add_test(NAME Cli.AnimateFramesOutsideExitsTwo
         COMMAND sh -c "$<TARGET_FILE:vobj> animate ${ASCENE} -o ${A}/f2 --frames 5:11 2>&1; test $? -eq 2")
set_tests_properties(Cli.AnimateFramesOutsideExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "--frames: '5:11' is not within 0:10")
add_test(NAME Cli.AnimateVideoWithoutFfmpegExitsTwo
         COMMAND sh -c "rm -rf ${A}/f3; PATH=/nonexistent $<TARGET_FILE:vobj> animate ${ASCENE} -o ${A}/f3 --video ${A}/v.mp4 2>&1; rc=$?; test ! -e ${A}/f3/frame_00000.png && test $rc -eq 2")
set_tests_properties(Cli.AnimateVideoWithoutFfmpegExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "--video needs ffmpeg, which is not on PATH")
# mpirun -np 2: two processes share the frames, which equal one process's byte for byte
# (tests/apps/animate_mpi.sh; skipped, 77, without mpirun or a vobj built with MPI).
add_test(NAME Cli.AnimateUnderMpirunEqualsOneProcess
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/animate_mpi.sh $<TARGET_FILE:vobj> ${ASCENE} ${A}/mpi)
set_tests_properties(Cli.AnimateUnderMpirunEqualsOneProcess PROPERTIES SKIP_RETURN_CODE 77
                     PASS_REGULAR_EXPRESSION "ok: 11 frames identical, shared by 2 processes" FAIL_REGULAR_EXPRESSION "FAIL:")
# With ffmpeg (scripts/packages.txt): a video of exactly the rendered frames (skipped, 77, without it).
add_test(NAME Cli.AnimateVideoHasEveryFrame
         COMMAND sh -c "command -v ffmpeg >/dev/null || exit 77; rm -f ${A}/v.mp4 && $<TARGET_FILE:vobj> animate ${ASCENE} -o ${A}/f4 --frames 2:9 --video ${A}/v.mp4 -q && \
ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,width,height -of csv=p=0 ${A}/v.mp4")
set_tests_properties(Cli.AnimateVideoHasEveryFrame PROPERTIES SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "48,40,8")
if(EXISTS ${VOBJ_SAMPLE_DATA_DIR}/phantoms/.complete)
  # vobj scene fan: the time steps where asked. The cardiac phantom has 256 columns of 0.7 mm
  # (sample_data/phantoms.cpp), so steps sit 179.2 mm + gap apart along x, centred on the series;
  # on an arc they turn by the asked angle about a vertical axis. The written scene renders.
  set(F ${CMAKE_CURRENT_BINARY_DIR}/fan)
  set(C ${VOBJ_SAMPLE_DATA_DIR}/phantoms/cardiac)
  add_test(NAME Cli.SceneFanPlacesStepsAlongX
           COMMAND sh -c "mkdir -p ${F} && $<TARGET_FILE:vobj> scene fan ${C} --steps 0,3,6 --gap 10 -o ${F}/x.json && \
python3 -c \"import json; d=json.load(open('${F}/x.json')); \
tx=[o.get('transform', {'matrix': [1,0,0,0]})['matrix'][3] for o in d['objects']]; \
print('steps', [s['time_index'] for s in d['sources']], 'x', [round(t, 3) for t in tx])\" && \
$<TARGET_FILE:vobj> render ${F}/x.json -o ${F}/x.png --width 96 --height 32")
  set_tests_properties(Cli.SceneFanPlacesStepsAlongX PROPERTIES PASS_REGULAR_EXPRESSION "steps \\[0, 3, 6\\] x \\[-189.2, 0, 189.2\\]\n.*x.png: 96x32")
  add_test(NAME Cli.SceneFanPlacesStepsOnAnArc
           COMMAND sh -c "mkdir -p ${F} && $<TARGET_FILE:vobj> scene fan ${C} --steps 1,2,3,4 --axis arc --arc-degrees 15 --by opacity -o ${F}/arc.json && \
python3 -c \"import json, math; d=json.load(open('${F}/arc.json')); \
m=[o['transform']['matrix'] for o in d['objects']]; \
print('angles', [round(math.degrees(math.atan2(x[4], x[0])), 6) for x in m], 'alpha', [round(o['transfer'][1][4], 3) for o in d['objects']])\"")
  set_tests_properties(Cli.SceneFanPlacesStepsOnAnArc PROPERTIES PASS_REGULAR_EXPRESSION "angles \\[-22.5, -7.5, 7.5, 22.5\\] alpha \\[0.15, 0.367, 0.583, 0.8\\]")
  add_test(NAME Cli.SceneFanPlaybackAnimatesTheTimePoint
           COMMAND sh -c "mkdir -p ${F} && $<TARGET_FILE:vobj> scene fan ${C} --steps 0,2,4,6,8 --playback -o ${F}/play.json && \
$<TARGET_FILE:vobj> animate ${F}/play.json -o ${F}/play --size 32x32 -q")
  set_tests_properties(Cli.SceneFanPlaybackAnimatesTheTimePoint PROPERTIES PASS_REGULAR_EXPRESSION "5 frames \\(0 to 4\\) of 32x32 at 10 fps")
  add_test(NAME Cli.SceneFanStepBeyondTheSeriesExitsTwo
           COMMAND sh -c "$<TARGET_FILE:vobj> scene fan ${C} --steps 0,10 -o ${F}/bad.json 2>&1; test $? -eq 2")
  set_tests_properties(Cli.SceneFanStepBeyondTheSeriesExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "time point 10 does not exist .* has 10\\)")
endif()
if(EXISTS ${VOBJ_SAMPLE_DATA_DIR}/phantoms/.complete)
  # vobj scene ghost --threshold: the phantom CT's bone and contrast (300 HU and up, largest
  # connected piece) as a label volume beside the scene; the scene moves that region by the asked
  # vector from 20 % to 90 % of the animation, and its first and last frames render.
  set(G ${CMAKE_CURRENT_BINARY_DIR}/ghost)
  add_test(NAME Cli.SceneGhostThresholdMovesTheLargestPiece
           COMMAND sh -c "rm -rf ${G} && mkdir -p ${G} && $<TARGET_FILE:vobj> scene ghost ${VOBJ_SAMPLE_DATA_DIR}/phantoms/ct --threshold 300:3000 --move -200,0,50 -o ${G}/g.json && \
python3 -c \"import json; d=json.load(open('${G}/g.json')); t=d['animation']['tracks'][0]; \
print('label', d['sources'][0]['label_path'], 'keys', [k['time'] for k in t['keys']], t['keys'][1]['value'])\" && \
$<TARGET_FILE:vobj> animate ${G}/g.json -o ${G}/frames --frames 0:0 --size 48x32 -q && $<TARGET_FILE:vobj> animate ${G}/g.json -o ${G}/frames --frames 24:24 --size 48x32 -q")
  set_tests_properties(Cli.SceneGhostThresholdMovesTheLargestPiece PROPERTIES PASS_REGULAR_EXPRESSION
    "g_region.nii.gz: [0-9]+ voxels in 300 to 3000, the largest of [0-9]+ pieces.*label g_region.nii.gz keys \\[0.4, 1.8\\] \\{'translate': \\[-200.0, 0.0, 50.0\\]\\}.*1 frames \\(0 to 0\\).*1 frames \\(24 to 24\\)")
  add_test(NAME Cli.SceneGhostEmptyRangeExitsTwo
           COMMAND sh -c "mkdir -p ${G} && $<TARGET_FILE:vobj> scene ghost ${VOBJ_SAMPLE_DATA_DIR}/phantoms/ct --threshold 5000:6000 -o ${G}/none.json 2>&1; test $? -eq 2")
  set_tests_properties(Cli.SceneGhostEmptyRangeExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "no voxel has a value from 5000")
  # vobj scene ghost --labels with the phantom's DICOM SEG: the same region (voxel count, scene) as
  # its NIfTI labels, and the scene renders (tests/apps/ghost_seg.sh).
  if(EXISTS ${VOBJ_SAMPLE_DATA_DIR}/phantoms/ct_seg.dcm)
    add_test(NAME Cli.SceneGhostSegLabelsEqualNiftiLabels
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ghost_seg.sh $<TARGET_FILE:vobj> ${VOBJ_SAMPLE_DATA_DIR}/phantoms ${G}_seg)
    set_tests_properties(Cli.SceneGhostSegLabelsEqualNiftiLabels PROPERTIES
      PASS_REGULAR_EXPRESSION "liver: seg [1-9][0-9]* voxels, nifti [1-9][0-9]* voxels\nscenes equal\n.*ok: ghost seg" FAIL_REGULAR_EXPRESSION "FAIL:")
  endif()
endif()
# vobj scene fusion end to end: the written scene loaded as the front ends load it (objects,
# geometry, SUV values, placement; typed errors), on the phantoms and on the ACRIN PET/CT.
if(TARGET vobj::scene_io AND TARGET vobj::io)
  vobj_add_test(test_scene_fusion SOURCES test_scene_fusion.cpp LIBS vobj::scene_io vobj::io vobj::render)
  target_compile_definitions(test_scene_fusion PRIVATE VOBJ_CLI="$<TARGET_FILE:vobj>")
  add_dependencies(test_scene_fusion vobj)
endif()
# vobj render --exact-boundaries turns the option on over the scene file's default (the stats say
# what was rendered).
set(E ${CMAKE_CURRENT_BINARY_DIR}/exact)
add_test(NAME Cli.RenderExactBoundariesFlag
         COMMAND sh -c "mkdir -p ${E} && $<TARGET_FILE:vobj> render ${PROJECT_SOURCE_DIR}/tests/regression/scenes/ball_shaded.json \
--width 24 --height 24 -o ${E}/plain.png --stats ${E}/plain.json && grep -q '\"exact_boundaries\": false' ${E}/plain.json && \
$<TARGET_FILE:vobj> render ${PROJECT_SOURCE_DIR}/tests/regression/scenes/ball_shaded.json --exact-boundaries \
--width 24 --height 24 -o ${E}/exact.png --stats ${E}/exact.json && grep '\"exact_boundaries\"' ${E}/exact.json")
set_tests_properties(Cli.RenderExactBoundariesFlag PROPERTIES PASS_REGULAR_EXPRESSION "\"exact_boundaries\": true")
# vobj animate of a presentation (the scene's bookmarks with animated transitions): every frame,
# each frame's step by its bookmark's name in --stats, nothing rebuilt but the faded object's
# visibility; --presentation on a scene without one is a one-line error with exit 2.
set(TSCENE ${CMAKE_CURRENT_SOURCE_DIR}/scenes/tour_ball.json)
add_test(NAME Cli.AnimatePresentationPlaysTheBookmarks
         COMMAND sh -c "rm -rf ${A}/tour && $<TARGET_FILE:vobj> animate ${TSCENE} -o ${A}/tour --stats ${A}/tour.json -q && \
ls ${A}/tour | grep -c '^frame_000[0-2][0-9].png$' && \
python3 -c \"import json; f=json.load(open('${A}/tour.json'))['frames']; print('steps', [x['step'] for x in f][4:7], [x['step'] for x in f][-1], 'rebuilt', int(sum(x['derived_builds'] + x['bricks_filled'] for x in f[1:])))\"")
set_tests_properties(Cli.AnimatePresentationPlaysTheBookmarks PROPERTIES PASS_REGULAR_EXPRESSION
  "21 frames \\(0 to 20\\) of 48x40 at 10 fps, a presentation of 2 steps.*\n21\nsteps \\['front', 'cut', 'cut'\\] cut rebuilt 0\n")
add_test(NAME Cli.AnimatePresentationWithoutOneExitsTwo
         COMMAND sh -c "$<TARGET_FILE:vobj> animate ${ASCENE} -o ${A}/none --presentation 2>&1; test $? -eq 2")
set_tests_properties(Cli.AnimatePresentationWithoutOneExitsTwo PROPERTIES PASS_REGULAR_EXPRESSION "animate_ball.json: --presentation: the scene has no \"presentation\"")
# vobj bench accuracy on the phantoms (tiny images, one timed frame): every scene and option set
# at every step with finite metrics, the error falling with the step, the cached ground truth
# giving the same errors (check_accuracy.py); --plot without a Python that has matplotlib still
# writes the JSON and says why there is no plot. Times are not judged.
set(ACC ${CMAKE_CURRENT_BINARY_DIR}/accuracy)
add_test(NAME Cli.BenchAccuracyJsonHasEveryPoint
         COMMAND sh -c "rm -rf ${ACC} && mkdir -p ${ACC} && \
$<TARGET_FILE:vobj> bench accuracy --synthetic --width 24 --height 24 --runs 1 --cache-dir ${ACC}/gt --json ${ACC}/a.json >/dev/null && \
VOBJ_PYTHON=/nonexistent/python3 $<TARGET_FILE:vobj> bench accuracy --synthetic --width 24 --height 24 --runs 1 --cache-dir ${ACC}/gt --plot ${ACC}/b.png && \
test ! -e ${ACC}/b.png && python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_accuracy.py ${ACC}/a.json ${ACC}/b.json")
set_tests_properties(Cli.BenchAccuracyJsonHasEveryPoint PROPERTIES PASS_REGULAR_EXPRESSION
  "no plot written \\(/nonexistent/python3 with matplotlib is needed: apt-get install python3-matplotlib\\).*ACCURACY-OK")
# With python3-matplotlib (scripts/packages.txt) the plot is written (skipped, 77, without it); its
# own folder, as the test above removes its folder when it starts.
add_test(NAME Cli.BenchAccuracyPlot
         COMMAND sh -c "/usr/bin/python3 -c 'import matplotlib' 2>/dev/null || exit 77; mkdir -p ${ACC}-plot && rm -f ${ACC}-plot/p.png && \
$<TARGET_FILE:vobj> bench accuracy --synthetic --scenes ct-bone pet-threshold --sets default exact --steps 2,1 --width 16 --height 16 --runs 1 --cache-dir ${ACC}-plot/gt --plot ${ACC}-plot/p.png && \
test -s ${ACC}-plot/p.png && od -An -c -N4 ${ACC}-plot/p.png")
set_tests_properties(Cli.BenchAccuracyPlot PROPERTIES SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "wrote .*p.png\n.*P +N +G")
if(TARGET vobj::render)
  vobj_add_test(test_pareto SOURCES test_pareto.cpp LIBS vobj::core)
  target_include_directories(test_pareto PRIVATE ${PROJECT_SOURCE_DIR}/apps)
endif()
# vobj bench interaction on the synthetic torso (tiny frames, one run): every level measured, the
# scene's default level marked, the full frame without error against itself and every coarse
# level with some (check_interaction.py). Times are not judged.
set(BI ${CMAKE_CURRENT_BINARY_DIR}/interaction)
add_test(NAME Cli.BenchInteractionMeasuresEveryLevel
         COMMAND sh -c "rm -rf ${BI} && mkdir -p ${BI} && \
$<TARGET_FILE:vobj> bench interaction --synthetic --width 40 --height 30 --frames 2 --runs 1 --levels 2x1,3x1,3x2 --json ${BI}/i.json && \
python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_interaction.py ${BI}/i.json")
set_tests_properties(Cli.BenchInteractionMeasuresEveryLevel PROPERTIES PASS_REGULAR_EXPRESSION
  "3x1 +14x10 .*\\(the scene's interaction level\\).*INTERACTION-OK")
# vobj bench vtk skips with its reason when the VTK peer or VTK's Python is absent, and runs on a
# tiny phantom when both are there (skipped, 77, otherwise).
add_test(NAME Cli.BenchVtkSkipsWithoutThePeer COMMAND $<TARGET_FILE:vobj> bench vtk --peer /nonexistent/vtk-peer)
set_tests_properties(Cli.BenchVtkSkipsWithoutThePeer PROPERTIES PASS_REGULAR_EXPRESSION
  "vtk benchmark skipped: the VTK peer /nonexistent/vtk-peer is not there")
add_test(NAME Cli.BenchVtkSkipsWithoutVtk
         COMMAND $<TARGET_FILE:vobj> bench vtk --peer ${CMAKE_CURRENT_LIST_FILE} --python /nonexistent/python3)
set_tests_properties(Cli.BenchVtkSkipsWithoutVtk PROPERTIES PASS_REGULAR_EXPRESSION
  "vtk benchmark skipped: /nonexistent/python3 is not there")
add_test(NAME Cli.BenchVtkRunsOnATinyPhantom
         COMMAND sh -c "out=$($<TARGET_FILE:vobj> bench vtk --peer ${PROJECT_SOURCE_DIR}/../shared/tools/vtk-peer --n 32 --width 48 --out ${CMAKE_CURRENT_BINARY_DIR}/vtk 2>&1); \
echo \"$out\" | grep -q 'benchmark skipped' && exit 77 || echo \"$out\"")
set_tests_properties(Cli.BenchVtkRunsOnATinyPhantom PROPERTIES SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION
  "VTK +[0-9]+ .*\nvobj +[0-9]+ .*\nratio .*image difference, shaded.*\nimage difference, unshaded")
