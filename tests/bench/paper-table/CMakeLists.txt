cairn_add_bench(paper-table SOURCES paper_table.cpp DEPS cairn_sim cairn_bench_filter Threads::Threads)
