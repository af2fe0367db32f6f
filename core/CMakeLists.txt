# core/: DSP, model, generation and training. No gRPC here.
# Sub-libraries: bailando_common (no LibTorch), bailando_audio (music front end), bailando_model
# (model + generation facade), bailando_corpus (synthetic music and dance), bailando_train.
foreach(part common audio model generation corpus train)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
