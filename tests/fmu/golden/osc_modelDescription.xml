<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="osc" guid="{GUID}" description="manta tick osc, dt = 0.01 s" generationTool="manta" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="osc" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="manta_core.c"/>
      <File name="manta_derivatives.c"/>
      <File name="manta_fmi2.c"/>
      <File name="manta_instance.c"/>
      <File name="manta_me.c"/>
      <File name="manta_model.c"/>
      <File name="manta_state.c"/>
      <File name="manta_tick.c"/>
      <File name="manta_tick_derivatives.c"/>
      <File name="manta_values.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="J"/>
    <Unit name="N"/>
    <Unit name="N.s/m"/>
    <Unit name="N/m"/>
    <Unit name="m"/>
    <Unit name="m/s"/>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="lifecycle and information messages (debug logging on)"/>
    <Category name="logStatusError" description="errors: refused calls and failed steps"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="osc.force" valueReference="0" description="force on the mass; latched at 20 Hz" causality="input" variability="continuous">
      <Real unit="N" start="0.25"/>
    </ScalarVariable>
    <ScalarVariable name="osc.sensor.reading[1]" valueReference="1" description="noisy position and speed (1); published at 25 Hz and held in between" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="osc.sensor.reading[2]" valueReference="2" description="noisy position and speed (2); published at 25 Hz and held in between" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="osc.energy" valueReference="3" description="mechanical energy" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="osc.spin[1]" valueReference="4" description="frame attitude (w)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.spin[2]" valueReference="5" description="frame attitude (x)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.spin[3]" valueReference="6" description="frame attitude (y)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.spin[4]" valueReference="7" description="frame attitude (z)" causality="output" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.stiffness" valueReference="8" description="spring constant" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N/m" start="4.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.damping" valueReference="9" description="damping coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.s/m" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="osc.position_start" valueReference="10" description="initial value of oscillator position" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.velocity_start" valueReference="11" description="initial value of oscillator velocity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude_start[1]" valueReference="12" description="initial value of a spinning frame (w) [World]" causality="parameter" variability="fixed" initial="exact">
      <Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude_start[2]" valueReference="13" description="initial value of a spinning frame (x) [World]" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude_start[3]" valueReference="14" description="initial value of a spinning frame (y) [World]" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude_start[4]" valueReference="15" description="initial value of a spinning frame (z) [World]" causality="parameter" variability="fixed" initial="exact">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="osc.position" valueReference="16" description="state oscillator position" causality="local" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="osc.velocity" valueReference="17" description="state oscillator velocity" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude[1]" valueReference="18" description="state a spinning frame (w) [World]" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude[2]" valueReference="19" description="state a spinning frame (x) [World]" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude[3]" valueReference="20" description="state a spinning frame (y) [World]" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.attitude[4]" valueReference="21" description="state a spinning frame (z) [World]" causality="local" variability="continuous" initial="calculated">
      <Real/>
    </ScalarVariable>
    <ScalarVariable name="osc.sensor.noise_sigma[1]" valueReference="22" description="sigma of sensor noise (1); the standard deviation of each tick's draw" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="osc.sensor.noise_sigma[2]" valueReference="23" description="sigma of sensor noise (2); the standard deviation of each tick's draw" causality="parameter" variability="tunable" initial="exact">
      <Real unit="m" start="0.1"/>
    </ScalarVariable>
    <ScalarVariable name="noise_seed" valueReference="24" description="seed of the noise generator (manta.runtime.rng); the same seed as Sim(seed=...) gives the same noisy run" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="noise_enabled" valueReference="25" description="draw the noise channels (false: all noise 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="2" dependencies=""/>
      <Unknown index="3" dependencies=""/>
      <Unknown index="4" dependencies=""/>
      <Unknown index="5" dependencies=""/>
      <Unknown index="6" dependencies=""/>
      <Unknown index="7" dependencies=""/>
      <Unknown index="8" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="2" dependencies="11 23 25 26"/>
      <Unknown index="3" dependencies="12 24 25 26"/>
      <Unknown index="4" dependencies="9 11 12"/>
      <Unknown index="5" dependencies="13 14 15 16"/>
      <Unknown index="6" dependencies="13 14 15 16"/>
      <Unknown index="7" dependencies="13 14 15 16"/>
      <Unknown index="8" dependencies="13 14 15 16"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
