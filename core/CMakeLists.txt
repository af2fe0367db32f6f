# core/: everything below the transports (no gRPC). Listed bottom-up: each library uses only the
# ones above it in this list (docs/architecture.md has the table).
add_subdirectory(common)      # bailando::common: constants, SMPL skeleton, file I/O, JSON, npy
add_subdirectory(audio)       # bailando::audio: the music front end
add_subdirectory(motion)      # bailando::motion: rest skeleton, kinematics, BVH / glTF writers
add_subdirectory(metrics)     # bailando::metrics: the paper's dance metrics (FID, diversity, BAS)
add_subdirectory(model)       # bailando::model: LibTorch modules and the GPT step engine
add_subdirectory(generation)  # bailando::generation: the plain-type facade over the model
add_subdirectory(render)      # bailando::render: stick-figure previews, GIF and video writers
add_subdirectory(corpus)      # bailando::corpus: the synthetic music + dance corpus
add_subdirectory(train)       # bailando::train: the three training stages and evaluation
