"""add_shared_logger: several signals in one VectorLogSink read back as one logger each would
log them (the arm loops log each rate this way: a system less per signal at every step)."""

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, DiscreteTimeIntegrator, LogVectorOutput

from drake_vs.log_collection import current_value, logged
from drake_vs.loops.parts import add_shared_logger


def test_shared_logger_reads_back_what_a_logger_per_signal_logs():
    builder = DiagramBuilder()
    ramp = builder.AddSystem(DiscreteTimeIntegrator(2, 0.001))
    rate = builder.AddSystem(ConstantVectorSource([0.3, -1.7]))
    builder.Connect(rate.get_output_port(), ramp.get_input_port())
    constant = builder.AddSystem(ConstantVectorSource([1.0, 2.0, 3.0]))
    ports = {"ramp": ramp.get_output_port(), "constant": constant.get_output_port(), "rate": rate.get_output_port()}
    shared = add_shared_logger(builder, ports, 0.01, "test")
    own = {name: LogVectorOutput(port, builder, publish_period=0.01) for name, port in ports.items()}
    diagram = builder.Build()
    assert diagram.GetSubsystemByName("test_log") is shared["ramp"].logger
    assert [(s.start, s.size) for s in shared.values()] == [(0, 2), (2, 3), (5, 2)]
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1234)
    context = simulator.get_context()
    for name in ports:
        t, values = logged(shared[name], context)
        own_t, own_values = logged(own[name], context)
        assert len(t) == 13
        np.testing.assert_array_equal(t, own_t)
        np.testing.assert_array_equal(values, own_values)
        np.testing.assert_array_equal(current_value(shared[name], context), current_value(own[name], context))
    assert current_value(shared["ramp"], context)[0] > logged(shared["ramp"], context)[1][-1, 0]
