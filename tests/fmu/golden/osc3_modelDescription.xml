<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="osc" instantiationToken="{GUID}" description="manta tick osc, dt = 0.01 s" generationTool="manta" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="osc" needsExecutionTool="false" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="true" canSerializeFMUState="true" providesDirectionalDerivatives="true" providesAdjointDerivatives="true" providesPerElementDependencies="false" canHandleVariableCommunicationStepSize="true" maxOutputDerivativeOrder="0" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesEvaluateDiscreteStates="false" fixedInternalStepSize="0.01"/>
  <UnitDefinitions>
    <Unit name="J"/>
    <Unit name="N"/>
    <Unit name="N.s/m"/>
    <Unit name="N/m"/>
    <Unit name="m"/>
    <Unit name="m/s"/>
    <Unit name="s"/>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="lifecycle and information messages (debug logging on)"/>
    <Category name="logStatusError" description="errors: refused calls and failed steps"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="osc.force" valueReference="0" description="force on the mass; latched at 20 Hz" causality="input" variability="continuous" unit="N" start="0.25"/>
    <Float64 name="osc.sensor.reading" valueReference="1" description="noisy position and speed; published at 25 Hz and held in between" causality="output" variability="discrete" initial="calculated" unit="m">
      <Dimension start="2"/>
    </Float64>
    <Float64 name="osc.energy" valueReference="3" description="mechanical energy" causality="output" variability="continuous" initial="calculated" unit="J"/>
    <Float64 name="osc.spin" valueReference="4" description="frame attitude" causality="output" variability="continuous" initial="calculated">
      <Dimension start="4"/>
    </Float64>
    <Float64 name="osc.stiffness" valueReference="8" description="spring constant" causality="parameter" variability="tunable" initial="exact" unit="N/m" start="4.0"/>
    <Float64 name="osc.damping" valueReference="9" description="damping coefficient" causality="parameter" variability="tunable" initial="exact" unit="N.s/m" start="0.3"/>
    <Float64 name="osc.position_start" valueReference="10" description="initial value of oscillator position" causality="parameter" variability="fixed" initial="exact" unit="m" start="1.0"/>
    <Float64 name="osc.velocity_start" valueReference="11" description="initial value of oscillator velocity" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="0.0"/>
    <Float64 name="osc.attitude_start" valueReference="12" description="initial value of a spinning frame [World]" causality="parameter" variability="fixed" initial="exact" start="1.0 0.0 0.0 0.0">
      <Dimension start="4"/>
    </Float64>
    <Float64 name="osc.position" valueReference="16" description="state oscillator position" causality="local" variability="continuous" initial="calculated" unit="m"/>
    <Float64 name="osc.velocity" valueReference="17" description="state oscillator velocity" causality="local" variability="continuous" initial="calculated" unit="m/s"/>
    <Float64 name="osc.attitude" valueReference="18" description="state a spinning frame [World]" causality="local" variability="continuous" initial="calculated">
      <Dimension start="4"/>
    </Float64>
    <Float64 name="osc.sensor.noise_sigma" valueReference="22" description="sigma of sensor noise; the standard deviation of each tick's draw" causality="parameter" variability="tunable" initial="exact" unit="m" start="0.05 0.1">
      <Dimension start="2"/>
    </Float64>
    <Int32 name="noise_seed" valueReference="24" description="seed of the noise generator (manta.runtime.rng); the same seed as Sim(seed=...) gives the same noisy run" causality="parameter" variability="fixed" initial="exact" start="0"/>
    <Boolean name="noise_enabled" valueReference="25" description="draw the noise channels (false: all noise 0)" causality="parameter" variability="fixed" initial="exact" start="true"/>
    <Float64 name="time" valueReference="26" description="simulation time" causality="independent" variability="continuous" unit="s"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies=""/>
    <Output valueReference="3" dependencies=""/>
    <Output valueReference="4" dependencies=""/>
    <InitialUnknown valueReference="1" dependencies="10 11 22 24 25"/>
    <InitialUnknown valueReference="3" dependencies="8 10 11"/>
    <InitialUnknown valueReference="4" dependencies="12"/>
  </ModelStructure>
</fmiModelDescription>
