autotour_module(io
  SOURCES read_scan.cc cloud_builder.cc ply_reader.cc ply_writer.cc pcd_reader.cc lzf.cc
          las_reader.cc copc.cc text_reader.cc image_io.cc
          laz/arithmetic_decoder.cc laz/integer_decompressor.cc laz/laszip_vlr.cc
          laz/pointwise_items.cc laz/chunk_decoder.cc laz/layered_chunk.cc
  DEPS autotour_cloud PNG::PNG
  TESTS ply_reader_test.cc pcd_reader_test.cc las_reader_test.cc copc_test.cc text_reader_test.cc
        read_scan_test.cc cloud_builder_test.cc laz/arithmetic_decoder_test.cc
        laz_reader_test.cc laz/layered_chunk_test.cc)
