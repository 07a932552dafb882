# tour: recording a tour's outputs (trajectory, metrics, summary, frames, video, report) and the
# options of a run as JSON (config files, summary.json).
autotour_module(tour
  SOURCES checkpoint.cc config.cc frame_writer.cc metrics.cc output_dir.cc recorder.cc report.cc report_images.cc summary.cc
          svg_plot.cc trajectory.cc video.cc export.cc
  DEPS autotour_control autotour_io nlohmann_json::nlohmann_json PNG::PNG
  TESTS checkpoint_test.cc config_test.cc frame_writer_test.cc output_dir_test.cc recorder_test.cc report_test.cc trajectory_test.cc
        video_test.cc
  TEST_DEPS autotour_synth)
