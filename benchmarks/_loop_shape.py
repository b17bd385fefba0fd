"""The floor under the free-camera loop's shape: its five Python systems (the hold's pose and
its update, the point camera, the controller's update, the judge) wired as the loop wires them,
with the loop's loggers and C++ Demultiplexer, but doing no numerics at all.

Two variants:

* ``"loop"``: each system crosses into pydrake as the shipped one does per sample (the same
  ``EvalBasicVector(...).get_value()`` reads, state and output writes, ``get_time``);
* ``"minimal"``: each system makes one read and one write (what any Python LeafSystem doing
  something needs).

The difference between the shipped loop and ``"loop"`` is the numerics (the compiled kernels);
``"minimal"`` is what five Python systems cost on this pydrake whatever they compute.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, LogVectorOutput

from _timing import best_per_sample

N = 4  # points, as tutorial4pts


def build(period: float, crossings: str):
    minimal = crossings == "minimal"

    class Hold(LeafSystem):  # FreeCamera with its exact hold: pose(t) from [pose_k; t_k] and the twist
        def __init__(self):
            super().__init__()
            self.twist = self.DeclareVectorInputPort("camera_twist", 6)
            self.held = self.DeclareDiscreteState(8)
            self.pose = self.DeclareVectorOutputPort("camera_pose", 7, self.calc)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.update)

        def calc(self, context, output):
            if minimal:
                output.get_mutable_value()[:] = self.twist.EvalBasicVector(context).get_value()[:1]
                return
            context.get_discrete_state().get_value(self.held)
            self.twist.EvalBasicVector(context).get_value()
            context.get_time()
            output.get_mutable_value()

        def update(self, context, discrete_state):
            held = discrete_state.get_mutable_value(self.held)
            held[:7] = self.pose.EvalBasicVector(context).get_value()
            if not minimal:
                held[7] = context.get_time()

    class Camera(LeafSystem):  # PointCamera's measurement [s; Z; visible]
        def __init__(self):
            super().__init__()
            self.camera_pose = self.DeclareVectorInputPort("camera_pose", 7)
            self.target_pose = self.DeclareVectorInputPort("target_pose", 7)
            self.DeclareVectorOutputPort("measurement", 4 * N, self.calc)

        def calc(self, context, output):
            self.camera_pose.EvalBasicVector(context).get_value()
            if not minimal:
                self.target_pose.EvalBasicVector(context).get_value()
            output.get_mutable_value()

    class Controller(LeafSystem):  # IbvsController's sampled update
        def __init__(self):
            super().__init__()
            self.ins = [self.DeclareVectorInputPort(name, size) for name, size in
                        (("features", 2 * N), ("depths", N), ("desired_features", 2 * N), ("desired_depths", N),
                         ("feature_valid", N))]
            self.twist = self.DeclareDiscreteState(6)
            self.condition = self.DeclareDiscreteState(1)
            self.sample_time = self.DeclareDiscreteState(1)
            for name, index in (("camera_twist", self.twist), ("condition", self.condition),
                                ("sample_time", self.sample_time)):
                self.DeclareStateOutputPort(name, index)
            self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.update)

        def update(self, context, discrete_state):
            for port in self.ins[:1] if minimal else self.ins:
                port.EvalBasicVector(context).get_value()
            if not minimal:
                self.ins[-1].HasValue(context)
            discrete_state.get_mutable_value(self.twist)
            if not minimal:
                discrete_state.get_mutable_vector(self.condition).SetAtIndex(0, 1.0)
                discrete_state.get_mutable_vector(self.sample_time).SetAtIndex(0, context.get_time())

    class Judge(LeafSystem):  # RunJudge's periodic publish
        def __init__(self):
            super().__init__()
            self.ins = [self.DeclareVectorInputPort(name, size) for name, size in
                        (("features", 2 * N), ("desired_features", 2 * N), ("depths", N), ("valid", N),
                         ("camera_twist", 6), ("interaction_condition", 1))]
            self.depth_limit = self.DeclareNumericParameter(BasicVector([np.inf]))
            self.DeclarePeriodicPublishEvent(period, 0.0, self.judge)

        def judge(self, context):
            for port in self.ins[:1] if minimal else self.ins[:5]:
                port.EvalBasicVector(context).get_value()
            if not minimal:
                self.ins[5].EvalBasicVector(context).GetAtIndex(0)
                context.get_numeric_parameter(self.depth_limit).GetAtIndex(0)
            return EventStatus.Succeeded()

    builder = DiagramBuilder()
    hold, camera = builder.AddSystem(Hold()), builder.AddSystem(Camera())
    controller, judge = builder.AddSystem(Controller()), builder.AddSystem(Judge())
    target = builder.AddSystem(ConstantVectorSource(np.r_[1.0, 0, 0, 0, 0, 0, 1]))
    desired_s = builder.AddSystem(ConstantVectorSource(np.zeros(2 * N)))
    desired_z = builder.AddSystem(ConstantVectorSource(np.ones(N)))
    split = builder.AddSystem(Demultiplexer([2 * N, N, N]))
    builder.Connect(hold.get_output_port(), camera.get_input_port(0))
    builder.Connect(target.get_output_port(), camera.get_input_port(1))
    builder.Connect(camera.get_output_port(), split.get_input_port())
    features, depths, visible = (split.get_output_port(i) for i in range(3))
    for port, source in zip(controller.ins, (features, depths, desired_s.get_output_port(),
                                             desired_z.get_output_port(), visible)):
        builder.Connect(source, port)
    twist, condition, sample_time = (controller.get_output_port(i) for i in range(3))
    builder.Connect(twist, hold.get_input_port())
    for port, source in zip(judge.ins, (features, desired_s.get_output_port(), depths, visible, twist, condition)):
        builder.Connect(source, port)
    for port in (features, hold.get_output_port(), target.get_output_port(), sample_time, twist):
        LogVectorOutput(port, builder, period)
    return builder.Build()


def seconds_per_sample(duration: float, period: float, repeat: int, crossings: str) -> float:
    """Best wall time per sample of ``duration`` s of the shape (``crossings`` "loop" or
    "minimal"), as the loop's cases are timed."""
    return best_per_sample(build(period, crossings), duration, period, repeat)
