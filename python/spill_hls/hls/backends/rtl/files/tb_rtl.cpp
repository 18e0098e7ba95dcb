// spill-hls: the RTL testbench. Verilator's model of the generated top (class Vtop), driven one
// tick per spill sample as the csim's testbench drives the C++ top: one spill per input line of
// raw sample words (the input precision's raw integers), reset_state on each spill's first sample,
// one raw action word per tick written per output line. The cycles from each start edge to valid
// after it are counted (the design's LATENCY); the largest is written as "# latency_cycles N" at the end of
// the output.
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "Vtop.h"
#include "verilated.h"

#ifndef OUT_W
#error "OUT_W (the action word's width) must be defined"
#endif

static void tick(Vtop& top) {
    top.clk = 0;
    top.eval();
    top.clk = 1;
    top.eval();
}

int main(int argc, char** argv) {
    if (argc != 3) {
        std::cerr << "usage: tb_rtl INPUTS OUTPUTS\n";
        return 2;
    }
    std::ifstream in(argv[1]);
    std::ofstream out(argv[2]);
    if (!in || !out) {
        std::cerr << "tb_rtl: cannot open the input or the output file\n";
        return 2;
    }
    VerilatedContext context;
    Vtop top(&context);
    top.start = 0;
    top.reset_state = 0;
    tick(top);
    long long worst = 0;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream words(line);
        long long raw = 0;
        bool first = true;
        while (words >> raw) {
            top.s_raw = static_cast<uint64_t>(raw) & ((IN_W >= 64) ? ~0ULL : ((1ULL << IN_W) - 1));
            top.start = 1;
            top.reset_state = first ? 1 : 0;
            tick(top);
            top.start = 0;
            top.reset_state = 0;
            long long cycles = 0;
            while (!top.valid) {
                tick(top);
                if (++cycles > 100000) {
                    std::cerr << "tb_rtl: valid never rose\n";
                    return 1;
                }
            }
            worst = cycles > worst ? cycles : worst;
            uint64_t word = static_cast<uint64_t>(top.action);
            int64_t value = static_cast<int64_t>(word << (64 - OUT_W)) >> (64 - OUT_W);
            out << value << "\n";
            first = false;
        }
    }
    out << "# latency_cycles " << worst << "\n";
    top.final();
    return 0;
}
