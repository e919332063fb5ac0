# sg_core: types, formats and readers, configuration, registries, the dataset, the synthetic scene,
# the neural-Gaussian model and the optimisation (Adam, the stochastic driver, the training loop).
# It builds on the rasterizer only.
file(GLOB_RECURSE SG_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(sg_core ${SG_CORE_SOURCES})
target_include_directories(sg_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sg_core
  PUBLIC sg_rasterizer Eigen3::Eigen Ceres::ceres sg_opencv_core sg_opencv_imgproc sg_opencv_imgcodecs glog::glog
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json TBB::tbb)
sg_set_warnings(sg_core)

# The CLIP text embeddings the synthetic scene draws its names from, compiled in so that the
# generator needs no data files at run time.
set(SG_VOCAB_JSON ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/clip_vocabulary.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${SG_VOCAB_JSON})
file(READ ${SG_VOCAB_JSON} SG_VOCAB_TEXT)
# Written beside and copied only when it changed, so a reconfigure does not rebuild everything.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/clip_vocabulary_data.cc.new
  "namespace sg::synthetic {\nextern const char kClipVocabularyJson[];\n"
  "const char kClipVocabularyJson[] = R\"sgvocab(${SG_VOCAB_TEXT})sgvocab\";\n}\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/clip_vocabulary_data.cc.new ${CMAKE_CURRENT_BINARY_DIR}/clip_vocabulary_data.cc
               COPYONLY)
target_sources(sg_core PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/clip_vocabulary_data.cc)
# The dense products (of the stage-1 decoders and the clustering network) and the decoders' loops
# vectorise with the machine's SIMD and fused multiply-adds. Only these files, which have no Eigen.
if(SG_NATIVE)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/model/decoder_kernels.cc
                              ${CMAKE_CURRENT_SOURCE_DIR}/model/dense_product.cc
                              PROPERTIES COMPILE_OPTIONS "-march=native;-ffp-contract=fast")
endif()
