autotour_module(io
  SOURCES read_scan.cc cloud_builder.cc ply_reader.cc ply_writer.cc pcd_reader.cc lzf.cc
          las_reader.cc copc.cc text_reader.cc image_io.cc
          laz/arithmetic_decoder.cc laz/integer_decompressor.cc laz/laszip_vlr.cc
          laz/pointwise_items.cc laz/chunk_decoder.cc laz/layered_chunk.cc
          e57/e57_pages.cc e57/e57_xml.cc e57/e57_compressed_vector.cc e57/e57_reader.cc
          e57/e57_writer.cc
  DEPS autotour_cloud PNG::PNG
  TESTS ply_reader_test.cc pcd_reader_test.cc las_reader_test.cc copc_test.cc text_reader_test.cc
        read_scan_test.cc cloud_builder_test.cc laz/arithmetic_decoder_test.cc
        laz_reader_test.cc laz/layered_chunk_test.cc e57_reader_test.cc)
# The E57 reader's XML section (Debian libpugixml-dev); private: no io header includes it.
target_link_libraries(autotour_io PRIVATE pugixml::pugixml)
