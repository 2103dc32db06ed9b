# ruff: noqa: N802 - the method names are the service's RPC names, fixed by the proto
"""The NiDAQmx gRPC service of the simulated USB-6361: requests in, `SimulatedDaq` calls,
responses out.

Only the RPCs the nidaqmx 1.7.0 client issues for what the simulation models are written
here (docs/references.md §4, the RPCs the real client called); every other RPC of the 451 is
left to the generated base class, which answers UNIMPLEMENTED, and the call log records it.
Handlers raise `DaqmxStatus`; the interceptor (calllog.py) turns that into the real
server's error shape. Enum fields come as `x` / `x_raw` oneofs; the client sends `_raw`,
and the proto enum values equal the DAQmx constants, so either is read the same way.
"""

from __future__ import annotations

import dataclasses
import re
import time
from typing import Any

import numpy as np
from ni.protobuf.types import waveform_conversion
from nidaqmx._stubs import nidaqmx_pb2 as pb
from nidaqmx._stubs import nidaqmx_pb2_grpc as pb_grpc
from nidaqmx.constants import EveryNSamplesEventType, FillMode, TaskMode, UsageTypeCI
from nidaqmx.error_codes import DAQmxErrors
from session_pb2 import Session

from sim_backends.nidaqmx_grpc import (
    attributes,
    counter_inputs,
    digital,
    events,
    pulse_trains,
    raw_codes,
    refusals,
    storage,
    waveforms,
)
from sim_backends.nidaqmx_grpc.errors import DaqmxStatus, error_string, not_modelled
from sim_backends.nidaqmx_grpc.simulated_daq import SimulatedDaq

_SCOPES = (
    "SystemInfo|Device|Task|Chan|Read|Write|Buffer|Timing|Trig|Watchdog|ExportedSignal"
    "|PhysicalChan|Scale|CalInfo|RealTime|PersistedTask|PersistedChan|PersistedScale"
)
_ATTRIBUTE_RPC = re.compile(rf"^(Get|Set|Reset)({_SCOPES})Attribute(\w*)$")


def _enum(request: Any, field: str) -> int:
    which = request.WhichOneof(f"{field}_enum")
    return int(getattr(request, which)) if which else 0


def _has_task(request: Any) -> bool:
    return "task" in request.DESCRIPTOR.fields_by_name and request.HasField("task")


def _task_name(request: Any) -> str:
    return request.task.name


class SimulatedDaqService(pb_grpc.NiDAQmxServicer):
    def __init__(self, daq: SimulatedDaq) -> None:
        self.daq = daq

    # -- tasks --------------------------------------------------------------------------
    def CreateTask(self, request, context):
        name, new = self.daq.create_task(
            request.session_name, int(request.initialization_behavior), owner=context.peer()
        )
        return pb.CreateTaskResponse(task=Session(name=name), new_session_initialized=new)

    def CreateWatchdogTimerTaskEx(self, request, context):
        name, new = self.daq.create_watchdog_task(
            request.device_name,
            request.session_name,
            request.timeout,
            int(request.initialization_behavior),
            owner=context.peer(),
        )
        return pb.CreateWatchdogTimerTaskExResponse(
            task=Session(name=name), new_session_initialized=new
        )

    def ClearTask(self, request, context):
        events.wait_for_callbacks(self.daq, _task_name(request))
        self.daq.clear_task(_task_name(request))
        return pb.ClearTaskResponse()

    def StartTask(self, request, context):
        self.daq.start(_task_name(request))
        return pb.StartTaskResponse()

    def StopTask(self, request, context):
        name = _task_name(request)
        events.wait_for_callbacks(self.daq, name)
        try:
            # a warning travels in-band, as the real server returns DAQmx's status; nidaqmx
            # 1.7's gRPC interpreter does not look at it (docs/nidaqmx-sim.md)
            return pb.StopTaskResponse(status=self.daq.stop(name))
        finally:
            events.release_events(self.daq, name)

    def TaskControl(self, request, context):
        action = TaskMode(_enum(request, "action"))
        name = _task_name(request)
        if action == TaskMode.TASK_START:
            self.daq.start(name)
        elif action in (TaskMode.TASK_STOP, TaskMode.TASK_ABORT):
            events.wait_for_callbacks(self.daq, name)
            try:
                self.daq.stop(name)
            finally:
                events.release_events(self.daq, name)
        elif action in (TaskMode.TASK_VERIFY, TaskMode.TASK_COMMIT, TaskMode.TASK_RESERVE):
            self.daq.verify(name)
        elif action == TaskMode.TASK_UNRESERVE:
            self.daq.stop(name)
        else:
            raise not_modelled(f"task control {action.name}")
        return pb.TaskControlResponse()

    def IsTaskDone(self, request, context):
        return pb.IsTaskDoneResponse(is_task_done=self.daq.is_done(_task_name(request)))

    def WaitUntilTaskDone(self, request, context):
        name = _task_name(request)
        deadline = time.monotonic() + request.time_to_wait if request.time_to_wait >= 0 else None
        while not self.daq.is_done(name):
            if deadline is not None and time.monotonic() >= deadline:
                raise DaqmxStatus(DAQmxErrors.WAIT_UNTIL_DONE_DOES_NOT_INDICATE_DONE)
            time.sleep(0.005)
        return pb.WaitUntilTaskDoneResponse()

    def SelfTestDevice(self, request, context):
        self.daq.self_test(request.device_name)
        return pb.SelfTestDeviceResponse()

    def ResetDevice(self, request, context):
        self.daq.reset_device(request.device_name)
        return pb.ResetDeviceResponse()

    # -- channels and timing ------------------------------------------------------------
    def CreateAIVoltageChan(self, request, context):
        self.daq.add_ai_voltage_channels(
            _task_name(request),
            request.physical_channel,
            request.name_to_assign_to_channel,
            _enum(request, "terminal_config"),
            request.min_val,
            request.max_val,
            _enum(request, "units"),
            request.custom_scale_name,
        )
        return pb.CreateAIVoltageChanResponse()

    def CreateAIThrmcplChan(self, request, context):
        self.daq.add_ai_temperature_channels(
            _task_name(request),
            request.physical_channel,
            request.name_to_assign_to_channel,
            request.min_val,
            request.max_val,
            _enum(request, "units"),
            _enum(request, "thermocouple_type"),
            _enum(request, "cjc_source"),
        )
        return pb.CreateAIThrmcplChanResponse()

    def CreateAOVoltageChan(self, request, context):
        self.daq.add_ao_voltage_channels(
            _task_name(request),
            request.physical_channel,
            request.name_to_assign_to_channel,
            request.min_val,
            request.max_val,
            _enum(request, "units"),
            request.custom_scale_name,
        )
        return pb.CreateAOVoltageChanResponse()

    def CreateCOPulseChanFreq(self, request, context):
        self.daq.add_co_pulse_frequency_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            _enum(request, "units"),
            _enum(request, "idle_state"),
            request.initial_delay,
            request.freq,
            request.duty_cycle,
        )
        return pb.CreateCOPulseChanFreqResponse()

    def CreateCOPulseChanTime(self, request, context):
        self.daq.add_co_pulse_time_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            _enum(request, "units"),
            _enum(request, "idle_state"),
            request.initial_delay,
            request.low_time,
            request.high_time,
        )
        return pb.CreateCOPulseChanTimeResponse()

    def CreateCOPulseChanTicks(self, request, context):
        self.daq.add_co_pulse_ticks_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            request.source_terminal,
            _enum(request, "idle_state"),
            int(request.initial_delay),
            int(request.low_ticks),
            int(request.high_ticks),
        )
        return pb.CreateCOPulseChanTicksResponse()

    def CreateCICountEdgesChan(self, request, context):
        self.daq.add_ci_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            UsageTypeCI.COUNT_EDGES,
            edge=_enum(request, "edge"),
            initial_count=int(request.initial_count),
            direction=_enum(request, "count_direction"),
        )
        return pb.CreateCICountEdgesChanResponse()

    def _ci_measurement(self, request, measurement: UsageTypeCI, **extra) -> None:
        self.daq.add_ci_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            measurement,
            units=_enum(request, "units"),
            custom_scale=getattr(request, "custom_scale_name", ""),
            **extra,
        )

    def CreateCIFreqChan(self, request, context):
        self._ci_measurement(
            request,
            UsageTypeCI.FREQUENCY,
            edge=_enum(request, "edge"),
            method=_enum(request, "meas_method"),
        )
        return pb.CreateCIFreqChanResponse()

    def CreateCIPeriodChan(self, request, context):
        self._ci_measurement(
            request,
            UsageTypeCI.PERIOD,
            edge=_enum(request, "edge"),
            method=_enum(request, "meas_method"),
        )
        return pb.CreateCIPeriodChanResponse()

    def CreateCIPulseWidthChan(self, request, context):
        self._ci_measurement(
            request, UsageTypeCI.PULSE_WIDTH_DIGITAL, edge=_enum(request, "starting_edge")
        )
        return pb.CreateCIPulseWidthChanResponse()

    def CreateCIPulseChanFreq(self, request, context):
        self.daq.add_ci_channel(
            _task_name(request),
            request.counter,
            request.name_to_assign_to_channel,
            UsageTypeCI.PULSE_FREQ,
        )
        return pb.CreateCIPulseChanFreqResponse()

    def CreateDOChan(self, request, context):
        self.daq.add_digital_channels(
            _task_name(request),
            request.lines,
            request.name_to_assign_to_lines,
            _enum(request, "line_grouping"),
            output=True,
        )
        return pb.CreateDOChanResponse()

    def CreateDIChan(self, request, context):
        self.daq.add_digital_channels(
            _task_name(request),
            request.lines,
            request.name_to_assign_to_lines,
            _enum(request, "line_grouping"),
            output=False,
        )
        return pb.CreateDIChanResponse()

    # refused on purpose, with NI's error for it (refusals.py)
    def CreateAICurrentChan(self, request, context):
        raise refusals.measurement_the_device_lacks(
            self.daq.device, request.physical_channel, "ai", "current"
        )

    def CreateAIAccelChan(self, request, context):
        raise refusals.measurement_the_device_lacks(
            self.daq.device, request.physical_channel, "ai", "IEPE acceleration"
        )

    def CreateAOCurrentChan(self, request, context):
        raise refusals.measurement_the_device_lacks(
            self.daq.device, request.physical_channel, "ao", "current"
        )

    def ConfigureLogging(self, request, context):
        self.daq.configure_logging(
            _task_name(request),
            request.file_path,
            _enum(request, "logging_mode"),
            request.group_name,
            _enum(request, "operation"),
        )
        return pb.ConfigureLoggingResponse()

    def StartNewFile(self, request, context):
        self.daq.task(_task_name(request))
        raise not_modelled("starting a new TDMS file in a running task")

    def CfgSampClkTiming(self, request, context):
        self.daq.cfg_samp_clk_timing(
            _task_name(request),
            request.rate,
            request.source,
            _enum(request, "sample_mode"),
            int(request.samps_per_chan),
        )
        return pb.CfgSampClkTimingResponse()

    def CfgImplicitTiming(self, request, context):
        self.daq.cfg_implicit_timing(
            _task_name(request), _enum(request, "sample_mode"), int(request.samps_per_chan)
        )
        return pb.CfgImplicitTimingResponse()

    def CfgInputBuffer(self, request, context):
        self.daq.set_input_buffer(_task_name(request), int(request.num_samps_per_chan))
        return pb.CfgInputBufferResponse()

    # -- triggers -----------------------------------------------------------------------
    def CfgDigEdgeStartTrig(self, request, context):
        self.daq.cfg_start_trigger(
            _task_name(request), request.trigger_source, _enum(request, "trigger_edge")
        )
        return pb.CfgDigEdgeStartTrigResponse()

    def CfgDigEdgeRefTrig(self, request, context):
        self.daq.cfg_reference_trigger(
            _task_name(request),
            request.trigger_source,
            _enum(request, "trigger_edge"),
            int(request.pretrigger_samples),
        )
        return pb.CfgDigEdgeRefTrigResponse()

    def DisableStartTrig(self, request, context):
        self.daq.disable_trigger(_task_name(request), "start")
        return pb.DisableStartTrigResponse()

    def DisableRefTrig(self, request, context):
        self.daq.disable_trigger(_task_name(request), "reference")
        return pb.DisableRefTrigResponse()

    def CfgAnlgEdgeStartTrig(self, request, context):
        raise not_modelled("analog edge triggers (digital edges on PFI lines are modelled)")

    def CfgAnlgEdgeRefTrig(self, request, context):
        raise not_modelled("analog edge triggers (digital edges on PFI lines are modelled)")

    # -- reading and writing ------------------------------------------------------------
    def ReadAnalogF64(self, request, context):
        data, n = self.daq.read_analog(
            _task_name(request),
            int(request.num_samps_per_chan),
            request.timeout,
            int(request.array_size_in_samps),
        )
        if _enum(request, "fill_mode") == FillMode.GROUP_BY_SCAN_NUMBER.value:
            data = data.T
        return encode_read_analog_f64_response(data, n)

    def ReadAnalogWaveforms(self, request, context):
        name = _task_name(request)
        data, n, first = self.daq.read_analog_from(
            name, int(request.num_samps_per_chan), request.timeout, float("inf")
        )
        task = self.daq.task(name)
        acquisition = task.acquisition
        timing = task.timing
        messages = waveforms.analog_waveforms(
            data,
            [c.virtual_name for c in task.channels],
            _enum(request, "waveform_attribute_mode"),
            started_at_utc=getattr(acquisition, "started_at_utc", None),
            first_sample=first,
            rate_hz=None if timing is None else timing.rate_hz,
        )
        return pb.ReadAnalogWaveformsResponse(waveforms=messages, samps_per_chan_read=n)

    def _read_codes(self, request, array_size: int) -> tuple[np.ndarray, int]:
        name = _task_name(request)
        data, n = self.daq.read_analog(
            name, int(request.num_samps_per_chan), request.timeout, array_size
        )
        half_ranges = [c.half_range_v for c in self.daq.task(name).channels]
        return raw_codes.codes_from_volts(data, half_ranges), n

    def ReadBinaryI16(self, request, context):
        codes, n = self._read_codes(request, int(request.array_size_in_samps))
        if _enum(request, "fill_mode") == FillMode.GROUP_BY_SCAN_NUMBER.value:
            codes = codes.T
        return pb.ReadBinaryI16Response(read_array=codes.ravel().tolist(), samps_per_chan_read=n)

    def ReadRaw(self, request, context):
        bytes_per_sample = raw_codes.RAW_SAMPLE_BITS // 8
        channels = len(self.daq.task(_task_name(request)).channels)
        room = int(request.array_size_in_bytes) // bytes_per_sample
        codes, n = self._read_codes(request, room)
        # raw data comes in the device's order: one scan (every channel) after another
        return pb.ReadRawResponse(
            read_array=np.ascontiguousarray(codes.T, dtype="<i2").tobytes(),
            samps_read=n * channels,
            num_bytes_per_samp=bytes_per_sample,
        )

    def _read_counter(self, request, samples: int) -> np.ndarray:
        return counter_inputs.read(self.daq, _task_name(request), samples, request.timeout)

    def ReadCounterF64Ex(self, request, context):
        values = self._read_counter(request, int(request.num_samps_per_chan))[0]
        if _enum(request, "fill_mode") == FillMode.GROUP_BY_SCAN_NUMBER.value:
            values = values.T
        return pb.ReadCounterF64ExResponse(
            read_array=values.ravel().tolist(), samps_per_chan_read=values.shape[-1]
        )

    def ReadCounterF64(self, request, context):
        values = self._read_counter(request, int(request.num_samps_per_chan))[0]
        return pb.ReadCounterF64Response(
            read_array=values.ravel().tolist(), samps_per_chan_read=values.shape[-1]
        )

    def ReadCounterScalarF64(self, request, context):
        return pb.ReadCounterScalarF64Response(value=float(self._read_counter(request, 1)[0, 0, 0]))

    def ReadCounterScalarU32(self, request, context):
        return pb.ReadCounterScalarU32Response(value=int(self._read_counter(request, 1)[0, 0, 0]))

    def ReadCtrFreq(self, request, context):
        first, second = self._read_counter(request, int(request.num_samps_per_chan))
        return pb.ReadCtrFreqResponse(
            read_array_frequency=first.ravel().tolist(),
            read_array_duty_cycle=second.ravel().tolist(),
            samps_per_chan_read=first.shape[-1],
        )

    def ReadCtrTime(self, request, context):
        first, second = self._read_counter(request, int(request.num_samps_per_chan))
        return pb.ReadCtrTimeResponse(
            read_array_high_time=first.ravel().tolist(),
            read_array_low_time=second.ravel().tolist(),
            samps_per_chan_read=first.shape[-1],
        )

    def ReadCtrTicks(self, request, context):
        first, second = self._read_counter(request, int(request.num_samps_per_chan))
        return pb.ReadCtrTicksResponse(
            read_array_high_ticks=first.astype(int).ravel().tolist(),
            read_array_low_ticks=second.astype(int).ravel().tolist(),
            samps_per_chan_read=first.shape[-1],
        )

    def WriteCtrFreqScalar(self, request, context):
        self.daq.write_counter(
            _task_name(request), request.frequency, request.duty_cycle, request.auto_start
        )
        return pb.WriteCtrFreqScalarResponse()

    def WriteCtrFreq(self, request, context):
        written = self.daq.write_counter_samples(
            _task_name(request),
            list(zip(request.frequency, request.duty_cycle, strict=True)),
            request.auto_start,
        )
        return pb.WriteCtrFreqResponse(num_samps_per_chan_written=written)

    def WriteCtrTimeScalar(self, request, context):
        frequency, duty = pulse_trains.frequency_and_duty(request.high_time, request.low_time)
        self.daq.write_counter(_task_name(request), frequency, duty, request.auto_start)
        return pb.WriteCtrTimeScalarResponse()

    def WriteCtrTime(self, request, context):
        specs = [
            pulse_trains.frequency_and_duty(high, low)
            for high, low in zip(request.high_time, request.low_time, strict=True)
        ]
        written = self.daq.write_counter_samples(_task_name(request), specs, request.auto_start)
        return pb.WriteCtrTimeResponse(num_samps_per_chan_written=written)

    def _tick_specs(self, request, highs, lows) -> list[tuple[float, float]]:
        timebase = self.daq.counter_timebase_hz(_task_name(request))
        return [
            pulse_trains.frequency_and_duty(high / timebase, low / timebase)
            for high, low in zip(highs, lows, strict=True)
        ]

    def WriteCtrTicksScalar(self, request, context):
        [(frequency, duty)] = self._tick_specs(request, [request.high_ticks], [request.low_ticks])
        self.daq.write_counter(_task_name(request), frequency, duty, request.auto_start)
        return pb.WriteCtrTicksScalarResponse()

    def WriteCtrTicks(self, request, context):
        specs = self._tick_specs(request, request.high_ticks, request.low_ticks)
        written = self.daq.write_counter_samples(_task_name(request), specs, request.auto_start)
        return pb.WriteCtrTicksResponse(num_samps_per_chan_written=written)

    def WriteAnalogF64(self, request, context):
        name = _task_name(request)
        data = np.asarray(request.write_array, dtype=float)
        channels = len(self.daq.task(name).channels) or 1
        n = int(request.num_samps_per_chan)
        if _enum(request, "data_layout") == FillMode.GROUP_BY_SCAN_NUMBER.value:
            data = data.reshape(n, channels).T
        written = self.daq.write_analog_output(name, data.reshape(channels, n), request.auto_start)
        return pb.WriteAnalogF64Response(samps_per_chan_written=written)

    def WriteAnalogWaveforms(self, request, context):
        """nidaqmx 1.x's waveform writes: one nitypes AnalogWaveform per channel."""
        rows = [
            waveform_conversion.float64_analog_waveform_from_protobuf(w).scaled_data
            for w in request.waveforms
        ]
        name = _task_name(request)
        if len({row.size for row in rows}) > 1:
            raise DaqmxStatus(
                DAQmxErrors.INVALID_ATTRIBUTE_VALUE,
                "Every channel's waveform must have the same number of samples.",
                samps_per_chan_written=0,
            )
        data = np.vstack(rows) if rows else np.empty((0, 0))
        written = self.daq.write_analog_output(name, data, request.auto_start)
        return pb.WriteAnalogWaveformsResponse(samps_per_chan_written=written)

    def WriteDigitalWaveforms(self, request, context):
        """One nitypes DigitalWaveform per channel: a signal per line, a sample per row."""
        name = _task_name(request)
        waves = [waveform_conversion.digital_waveform_from_protobuf(w) for w in request.waveforms]
        per_channel = [
            np.asarray(w.data, dtype=np.uint8).reshape(w.sample_count, -1) for w in waves
        ]
        if self._is_clocked(request):
            levels = np.vstack([d.T for d in per_channel]).astype(float)
            written = self.daq.write_digital_samples(name, levels, request.auto_start)
        else:
            for k in range(per_channel[0].shape[0] if per_channel else 0):
                self.daq.write_digital(
                    name, [list(d[k] != 0) for d in per_channel], request.auto_start
                )
            written = per_channel[0].shape[0] if per_channel else 0
        return pb.WriteDigitalWaveformsResponse(samps_per_chan_written=written)

    def WriteAnalogScalarF64(self, request, context):
        self.daq.write_analog_output(_task_name(request), [request.value], request.auto_start)
        return pb.WriteAnalogScalarF64Response()

    # -- events -------------------------------------------------------------------------
    def RegisterEveryNSamplesEvent(self, request, context):
        name, n = _task_name(request), int(request.n_samples)
        event_type = _enum(request, "every_n_samples_event_type")
        events.register_every_n_samples(self.daq, name, event_type, n)
        transferred = event_type == EveryNSamplesEventType.TRANSFERRED_FROM_BUFFER.value
        event = events.EVERY_N_TRANSFERRED if transferred else events.EVERY_N_ACQUIRED
        stream = events.every_n_transferred_stream if transferred else events.every_n_samples_stream
        try:
            for samples in stream(self.daq, name, n, context):
                yield pb.RegisterEveryNSamplesEventResponse(
                    every_n_samples_event_type_raw=event_type, n_samples=samples
                )
        finally:  # a client that cancels without unregistering may register again
            events.unregister(self.daq, name, event)

    def UnregisterEveryNSamplesEvent(self, request, context):
        transferred = (
            _enum(request, "every_n_samples_event_type")
            == EveryNSamplesEventType.TRANSFERRED_FROM_BUFFER.value
        )
        event = events.EVERY_N_TRANSFERRED if transferred else events.EVERY_N_ACQUIRED
        events.unregister(self.daq, _task_name(request), event)
        return pb.UnregisterEveryNSamplesEventResponse()

    def RegisterDoneEvent(self, request, context):
        name = _task_name(request)
        events.register_done(self.daq, name)
        try:
            for status in events.done_stream(self.daq, name, context):
                yield pb.RegisterDoneEventResponse(status=status)
        finally:
            events.unregister(self.daq, name, events.DONE)

    def UnregisterDoneEvent(self, request, context):
        events.unregister(self.daq, _task_name(request), events.DONE)
        return pb.UnregisterDoneEventResponse()

    # -- digital I/O --------------------------------------------------------------------
    # Data come grouped by channel (the layout nidaqmx always uses): a channel's samples
    # one after another, and for ReadDigitalLines each sample as one byte per line.
    def _channel_lines(self, request) -> list[int]:
        return [len(c.lines) for c in self.daq.task(_task_name(request)).channels]

    def _is_clocked(self, request) -> bool:
        return self.daq.task(_task_name(request)).timing is not None

    def WriteDigitalLines(self, request, context):
        n = int(request.num_samps_per_chan)
        counts = self._channel_lines(request)
        flat = np.frombuffer(bytes(request.write_array), dtype=np.uint8) != 0
        if self._is_clocked(request):
            if any(count != 1 for count in counts):
                raise not_modelled("clocked line writes to channels of several lines (use U32)")
            written = self.daq.write_digital_samples(
                _task_name(request), flat.reshape(len(counts), n), request.auto_start
            )
            return pb.WriteDigitalLinesResponse(samps_per_chan_written=written)
        levels, start = [], 0
        for count in counts:
            levels.append(list(flat[start : start + count]))
            start += count
        written = self.daq.write_digital(_task_name(request), levels, request.auto_start)
        return pb.WriteDigitalLinesResponse(samps_per_chan_written=written)

    def _write_integers(self, request, values: list[int]) -> int:
        counts = self._channel_lines(request)
        n = len(values) // len(counts)
        if not self._is_clocked(request) and n > 1:
            # on demand, DAQmx writes the samples one after another: the last one stays
            per_channel = [values[c * n : (c + 1) * n] for c in range(len(counts))]
            for k in range(n):
                levels = [
                    digital.unpack(int(v[k]), c) for v, c in zip(per_channel, counts, strict=True)
                ]
                self.daq.write_digital(_task_name(request), levels, request.auto_start)
            return n
        if self._is_clocked(request):
            per_channel = np.asarray(values, dtype=np.int64).reshape(len(counts), n)
            rows = [
                [(per_channel[c] >> bit) & 1 for bit in range(count)]
                for c, count in enumerate(counts)
            ]
            levels = np.array([row for channel in rows for row in channel], dtype=float)
            return self.daq.write_digital_samples(_task_name(request), levels, request.auto_start)
        levels = [digital.unpack(int(v), c) for v, c in zip(values, counts, strict=True)]
        return self.daq.write_digital(_task_name(request), levels, request.auto_start)

    def WriteDigitalU32(self, request, context):
        written = self._write_integers(request, list(request.write_array))
        return pb.WriteDigitalU32Response(samps_per_chan_written=written)

    def WriteDigitalU8(self, request, context):
        written = self._write_integers(request, list(bytes(request.write_array)))
        return pb.WriteDigitalU8Response(samps_per_chan_written=written)

    def WriteDigitalScalarU32(self, request, context):
        self._write_integers(request, [request.value])
        return pb.WriteDigitalScalarU32Response()

    def _clocked_levels(self, request) -> list[np.ndarray]:
        """A clocked DI read: per channel, (lines, n) levels of 0/1."""
        name = _task_name(request)
        data, _ = self.daq.read_analog(
            name, int(request.num_samps_per_chan), request.timeout, float("inf")
        )
        out, start = [], 0
        for count in self._channel_lines(request):
            out.append(data[start : start + count].astype(np.uint8))
            start += count
        return out

    def ReadDigitalLines(self, request, context):
        if self._is_clocked(request):
            channels = self._clocked_levels(request)
            flat = b"".join(np.ascontiguousarray(c.T).tobytes() for c in channels)
            return pb.ReadDigitalLinesResponse(
                read_array=flat,
                samps_per_chan_read=channels[0].shape[1],
                num_bytes_per_samp=max(c.shape[0] for c in channels),
            )
        levels = self.daq.read_digital(_task_name(request))
        flat = bytes(int(level) for channel in levels for level in channel)
        return pb.ReadDigitalLinesResponse(
            read_array=flat, samps_per_chan_read=1, num_bytes_per_samp=max(map(len, levels))
        )

    def _integers(self, request) -> tuple[list[int], int]:
        if self._is_clocked(request):
            channels = self._clocked_levels(request)
            weights = [1 << np.arange(c.shape[0], dtype=np.int64)[:, None] for c in channels]
            values = [
                int(v) for c, w in zip(channels, weights, strict=True) for v in (c * w).sum(0)
            ]
            return values, channels[0].shape[1]
        return [digital.pack(c) for c in self.daq.read_digital(_task_name(request))], 1

    def ReadDigitalU32(self, request, context):
        values, n = self._integers(request)
        return pb.ReadDigitalU32Response(read_array=values, samps_per_chan_read=n)

    def ReadDigitalU8(self, request, context):
        values, n = self._integers(request)
        return pb.ReadDigitalU8Response(
            read_array=bytes(v & 0xFF for v in values), samps_per_chan_read=n
        )

    def ReadDigitalScalarU32(self, request, context):
        channels = self.daq.read_digital(_task_name(request))
        return pb.ReadDigitalScalarU32Response(value=digital.pack(channels[0]))

    # -- watchdog -----------------------------------------------------------------------
    def CfgWatchdogCOExpirStates(self, request, context):
        self.daq.configure_watchdog_co(
            _task_name(request), request.channel_names, list(request.expir_state_array)
        )
        return pb.CfgWatchdogCOExpirStatesResponse()

    def ControlWatchdogTask(self, request, context):
        self.daq.control_watchdog(_task_name(request), _enum(request, "action"))
        return pb.ControlWatchdogTaskResponse()

    # -- scales, saved tasks and channels (storage.py, persisted.py) -------------------------
    def _add_scale(self, scale) -> None:
        with self.daq.lock:
            self.daq.storage.add_scale(scale)

    def CreateLinScale(self, request, context):
        units = _enum(request, "pre_scaled_units")
        self._add_scale(
            storage.linear(
                request.name, request.slope, request.y_intercept, units, request.scaled_units
            )
        )
        return pb.CreateLinScaleResponse()

    def CreateMapScale(self, request, context):
        self._add_scale(
            storage.mapped(
                request.name,
                (request.prescaled_min, request.prescaled_max),
                (request.scaled_min, request.scaled_max),
                _enum(request, "pre_scaled_units"),
                request.scaled_units,
            )
        )
        return pb.CreateMapScaleResponse()

    def CreatePolynomialScale(self, request, context):
        self._add_scale(
            storage.polynomial(
                request.name,
                list(request.forward_coeffs),
                list(request.reverse_coeffs),
                _enum(request, "pre_scaled_units"),
                request.scaled_units,
            )
        )
        return pb.CreatePolynomialScaleResponse()

    def CreateTableScale(self, request, context):
        self._add_scale(
            storage.table(
                request.name,
                list(request.prescaled_vals),
                list(request.scaled_vals),
                _enum(request, "pre_scaled_units"),
                request.scaled_units,
            )
        )
        return pb.CreateTableScaleResponse()

    def CalculateReversePolyCoeff(self, request, context):
        coefficients = storage.reverse_coefficients(
            list(request.forward_coeffs),
            request.min_val_x,
            request.max_val_x,
            int(request.num_points_to_compute),
            int(request.reverse_poly_order),
        )
        return pb.CalculateReversePolyCoeffResponse(reverse_coeffs=coefficients)

    def LoadTask(self, request, context):
        name, new = self.daq.load_task(request.session_name, owner=context.peer())
        return pb.LoadTaskResponse(task=Session(name=name), new_session_initialized=new)

    def AddGlobalChansToTask(self, request, context):
        from nidaqmx.utils import unflatten_channel_string

        names = unflatten_channel_string(request.channel_names)
        self.daq.add_global_channels(_task_name(request), names)
        return pb.AddGlobalChansToTaskResponse()

    def SaveTask(self, request, context):
        self.daq.save_task(_task_name(request), request.save_as, request.author)
        return pb.SaveTaskResponse()

    def SaveGlobalChan(self, request, context):
        self.daq.save_global_channel(
            _task_name(request), request.channel_name, request.save_as, request.author
        )
        return pb.SaveGlobalChanResponse()

    def SaveScale(self, request, context):
        with self.daq.lock:
            scale = self.daq.storage.scale(request.scale_name)
            saved = dataclasses.replace(scale, name=request.save_as or scale.name, saved=True)
            saved.author = request.author
            self.daq.storage.scales[saved.name] = saved
        return pb.SaveScaleResponse()

    def DeleteSavedTask(self, request, context):
        with self.daq.lock:
            saved = self.daq.storage.saved_task(request.task_name)
            for channel in saved.channel_names:
                self.daq.storage.channels.pop(channel, None)
            del self.daq.storage.tasks[request.task_name]
        return pb.DeleteSavedTaskResponse()

    def DeleteSavedGlobalChan(self, request, context):
        with self.daq.lock:
            self.daq.storage.global_channel(request.channel_name)
            del self.daq.storage.channels[request.channel_name]
        return pb.DeleteSavedGlobalChanResponse()

    def DeleteSavedScale(self, request, context):
        with self.daq.lock:
            self.daq.storage.scale(request.scale_name)
            del self.daq.storage.scales[request.scale_name]
        return pb.DeleteSavedScaleResponse()

    # -- power-up states ----------------------------------------------------------------
    def SetAnalogPowerUpStatesWithOutputType(self, request, context):
        self.daq.set_analog_power_up_states(
            request.channel_names, list(request.state_array), list(request.channel_type_array)
        )
        return pb.SetAnalogPowerUpStatesWithOutputTypeResponse()

    def GetAnalogPowerUpStatesWithOutputType(self, request, context):
        states, kinds = self.daq.analog_power_up_states(request.channel_names)
        return pb.GetAnalogPowerUpStatesWithOutputTypeResponse(
            state_array=states, channel_type_array=kinds, channel_type_array_raw=kinds
        )

    def SetDigitalPowerUpStates(self, request, context):
        for entry in request.power_up_states:
            self.daq.set_digital_power_up_state(
                request.device_name, entry.channel_names, int(entry.state)
            )
        return pb.SetDigitalPowerUpStatesResponse()

    def GetDigitalPowerUpStates(self, request, context):
        names = list(request.channel_name)
        # a repeated field; nidaqmx 1.7 fills it from one string, which protobuf splits into
        # its characters
        lines = "".join(names) if all(len(n) == 1 for n in names) else ", ".join(names)
        states = self.daq.digital_power_up_states(request.device_name, lines)
        return pb.GetDigitalPowerUpStatesResponse(power_up_states=states)

    # -- errors -------------------------------------------------------------------------
    def GetErrorString(self, request, context):
        return pb.GetErrorStringResponse(error_string=error_string(int(request.error_code)))


def _varint(value: int) -> bytes:
    out = bytearray()
    while True:
        byte, value = value & 0x7F, value >> 7
        if not value:
            out.append(byte)
            return bytes(out)
        out.append(byte | 0x80)


def encode_read_analog_f64_response(data: np.ndarray, samps_per_chan_read: int) -> bytes:
    """ReadAnalogF64Response, serialized by hand: status 0, read_array, samps_per_chan_read.

    The hot path of every simulated read. Building the message from a Python list costs
    ~0.14 ms per 6000 doubles; a packed repeated double is just its little-endian bytes
    behind a tag and a length, so this is ~100x cheaper. The interceptor passes bytes
    through unserialized; tests/drivers/test_nidaq_device.py checks this equals protobuf's own.
    """
    payload = np.ascontiguousarray(data, dtype="<f8").tobytes()
    out = b""
    if payload:
        out += b"\x12" + _varint(len(payload)) + payload  # field 2, length-delimited
    if samps_per_chan_read:
        out += b"\x18" + _varint(samps_per_chan_read)  # field 3, varint
    return out


def _attribute_handler(method: str, verb: str, scope: str, value_type: str):
    response_type = getattr(pb, f"{method}Response")
    # Int32 values are enums in the proto: the client reads `value_raw`, not `value`
    value_field = "value_raw" if "value_raw" in response_type.DESCRIPTOR.fields_by_name else "value"

    def handler(self: SimulatedDaqService, request, context):
        target = attributes.Target(
            self.daq,
            task=self.daq.task(request.task.name) if _has_task(request) else None,
            channel=getattr(request, "channel", "")
            or getattr(request, "lines", "")
            or getattr(request, "physical_channel", "")
            or getattr(request, "scale_name", "")
            or getattr(request, "task_name", ""),
            device_name=getattr(request, "device_name", ""),
        )
        attribute = _enum(request, "attribute")
        if verb == "Get":
            value = attributes.get(scope, value_type, attribute, target)
            return response_type(**{value_field: value})
        if verb == "Set":
            fields = request.DESCRIPTOR.fields_by_name
            value = _enum(request, "value") if "value_raw" in fields else request.value
            attributes.set_(scope, value_type, attribute, target, value)
            return response_type()
        attributes.reset(scope, attribute, target)
        return response_type()

    handler.__name__ = method
    return handler


# Every attribute RPC of a scope the device has: known ids answer, others are refused as not
# modelled (-200197) rather than UNIMPLEMENTED, so the client gets a DaqError naming the id.
for _method in dir(pb_grpc.NiDAQmxServicer):
    _match = _ATTRIBUTE_RPC.match(_method)
    if _match:
        setattr(SimulatedDaqService, _method, _attribute_handler(_method, *_match.groups()))
